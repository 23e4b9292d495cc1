# Forward selection (k additions) then best-improvement swap local search; deterministic, ends by itself.
name: greedy
max_evaluations: 1000  # a cap only: on N = 11 greedy converges in well under 200 evaluations
