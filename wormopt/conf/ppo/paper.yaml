# MaskablePPO. The study fixes the first five (its Table 2); the rest are our choices, each explained.
learning_rate: 1.0e-3          # study: actor learning rate
critic_learning_rate: 1.0e-2   # study: critic learning rate (a second optimizer parameter group)
gamma: 0.98                    # study
gae_lambda: 0.95               # study
clip_range: 0.2                # study
n_steps: 20                    # per env and update: one paper episode (H = 20) per copy
batch_size: 128                # 32 envs x 20 steps = 640 transitions -> 5 minibatches
n_epochs: 10                   # SB3's default
regularizer: log_barrier       # what ent_coef weights: log_barrier (mean log-probability of the allowed
                               # actions) or entropy. Entropy lets a choice that looks worse early die out;
                               # budget 8 then misses its optimum in 3 of 3 seeds (wormopt/training/regularizer.py)
ent_coef: 0.03                 # regulariser weight at the start ...
ent_coef_final: 0.0            # ... linear to this at the end (null: constant), so the policy ends greedy
vf_coef: 0.5                   # SB3's default
max_grad_norm: 0.5             # SB3's default
shared_layers: [64]            # the study's "shared feature extraction layers" (tanh)
actor_layers: [64]             # actor head after the shared layers
critic_layers: [64]            # critic head after the shared layers
total_timesteps: 40000         # every Table 3/4 constraint reaches its optimum (bench/bench_training.py);
                               # budget 8, the slowest, by 19,840-33,280
torch_threads: 1               # one core per run; sweeps run one run per core
policy: mlp                    # mlp: the study's dense layers; segments: per-segment features along the body
                               # (wormopt/training/segments.py), the same weights for any N (placement env only)
segment_channels: 32           # segments policy: channels per segment
segment_kernel: 5              # segments policy: convolution width along the body (odd)
segment_depth: 2               # segments policy: convolutions (each reaches (kernel - 1) / 2 segments further)
init_from: null                # a run directory or model.zip whose policy weights start this run (a warm start;
                               # with the segments policy it may come from another N)
