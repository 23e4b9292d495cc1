# (1+1) EA with swap mutation (exactly k kept; bit flips without a budget), seeded random start.
name: ea
max_evaluations: 100   # same cap as random
ea:
  variant: standard    # standard: 1 + Poisson(rate) swaps; fast: power-law swaps, P(s) ~ s^-beta (Doerr et al. 2017)
  rate: 1.0            # mean swaps beyond the first (standard): 1 + Poisson(1), mean 2
  beta: 1.5            # the power law's exponent (fast), as Doerr et al. recommend
  steps: 100000        # offspring at most; max_evaluations ends the run first
  patience: 1000       # consecutive repeated offspring (free): converged, stop
