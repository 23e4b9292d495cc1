# Optuna's TPE (Bayesian) sampler, ask/tell, one categorical {0,1} per free segment, exact-k repair.
name: tpe
max_evaluations: 100    # same cap as random
tpe:
  n_startup_trials: 10  # random trials before the model: Optuna's default
  multivariate: true    # a joint density over segments: the best segments depend on each other
  patience: 30          # consecutive repeated suggestions after which TPE has converged and stops
