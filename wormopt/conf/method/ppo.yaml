# Training, not search: MaskablePPO (conf/ppo) picks the configuration; the search settings are unused.
name: ppo
max_evaluations: 100000  # a cap that never binds by default: a timestep simulates at most one new configuration,
                         # so 40,000 timesteps charge at most 40,000 (wormopt/training/budget.py counts them)
