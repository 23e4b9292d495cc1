# The engineer's first try: every contiguous block of k free segments in one batch (at most N - k + 1), then
# best-improvement swap local search from the best block (greedy's); deterministic, ends by itself.
name: block
max_evaluations: 1000  # a cap only, like greedy's
