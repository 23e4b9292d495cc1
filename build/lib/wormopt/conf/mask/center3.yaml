# masked (unavailable) segments, 1-based; custom sets: mask.segments=[2,9]
segments: [5, 6, 7]
