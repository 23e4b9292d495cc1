# MaskablePPO. The study fixes the first five (its Table 2); the rest are our choices, each explained.
learning_rate: 1.0e-3          # study: actor learning rate
critic_learning_rate: 1.0e-2   # study: critic learning rate (a second optimizer parameter group)
gamma: 0.98                    # study
gae_lambda: 0.95               # study
clip_range: 0.2                # study
n_steps: 20                    # per env and update: one paper episode (H = 20) per copy
batch_size: 128                # 32 envs x 20 steps = 640 transitions -> 5 minibatches
n_epochs: 10                   # SB3's default
ent_coef: 0.01                 # a little entropy keeps every segment explored early on
ent_coef_final: null           # null: constant; else linear to this value at the end of the run
vf_coef: 0.5                   # SB3's default
max_grad_norm: 0.5             # SB3's default
shared_layers: [64]            # the study's "shared feature extraction layers" (tanh)
actor_layers: [64]             # actor head after the shared layers
critic_layers: [64]            # critic head after the shared layers
total_timesteps: 20000         # enough for every Table 3/4 constraint (bench/bench_training.py)
torch_threads: 1               # one core per run; sweeps run one run per core
