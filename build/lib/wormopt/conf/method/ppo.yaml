# Training, not search: MaskablePPO (conf/ppo) picks the configuration; the search settings are unused.
name: ppo
max_evaluations: 100000  # no cap in practice: PPO's cost is ppo.total_timesteps, counted by the trainer
