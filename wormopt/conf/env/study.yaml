# MODEL.md 5 (paper) and 6 (placement). kind: auto picks placement when budget=k is set, else paper.
kind: auto
horizon: 20                 # control periods per paper episode (then truncation)
control_period_cycles: 1.0  # gait periods per control period
n_envs: 32                  # copies stepped together in one simulator call
vectorized: true            # false: DummyVecEnv of single envs (same transitions, slower)
exploring_starts: 0.8       # placement, training only: 80 % of episodes start with one random allowed pick
                            # (exploring starts; budget 8 needs them: with 0 it misses its optimum in 3 of 3 seeds)
budgets: []                 # one placement policy across budgets, e.g. env.budgets=[1,2,3,4,5,6,7,8,9,10]:
                            # each episode draws its k (seeded); result.json's per_budget holds one row per k
