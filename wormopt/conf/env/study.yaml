# docs/model.md §5 (paper), §6 (placement). kind: auto: placement when budget=k or env.budgets is set, else paper.
kind: auto
horizon: 20                 # control periods per paper episode (then truncation)
control_period_cycles: 1.0  # gait periods per control period
n_envs: 32                  # copies stepped together in one simulator call
vectorized: true            # false: DummyVecEnv of single envs (same transitions, slower)
exploring_starts: 0.8       # placement, training only: 80 % of episodes start with one random allowed pick
                            # (exploring starts; budget 8 needs them: with 0 it misses its optimum in 3 of 3 seeds)
budgets: []                 # one placement policy across budgets, e.g. env.budgets=[1,2,3,4,5,6,7,8,9,10]:
                            # each episode draws its k (seeded); result.json's per_budget holds one row per k
                            # measured by bench/bench_multibudget.py (budgets 1..10, seeds 0..2): with the defaults
                            # 15 of 30 (budget, seed) pairs at the optimum; with ppo.total_timesteps=200000
                            # "ppo.shared_layers=[128]" "ppo.actor_layers=[128]" 26 of 30 (budget 5 misses in 3 of 3,
                            # budget 8 in 1 of 3); ten single-budget default runs: 30 of 30
