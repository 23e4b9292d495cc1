# docs/model.md §3: one contraction wave per body, f calibrated to 0.120 m/s at full activation.
a: 0.3       # deformation coefficient [-]
f: 1.335     # gait frequency [Hz]
dphi: null   # phase difference [rad]; null = 2 pi / n_segments
phase: index # docs/model.md §8: phase from the segment index, or rank (counts active segments only)
