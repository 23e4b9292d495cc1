# Simulated annealing with constraint-keeping moves (swap an active and an idle segment).
name: anneal
max_evaluations: 100   # same cap as random, so their anytime curves compare directly
anneal:
  t_start: 0.005       # [m/s] about the velocity gained by one good swap: bad moves are often accepted at first
  t_end: 0.0001        # [m/s] well below the smallest differences that matter (0.0005 m/s): greedy at the end
  steps: 5000          # proposals; revisits are free, so max_evaluations usually ends the run first
