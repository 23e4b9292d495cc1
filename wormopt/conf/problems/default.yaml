# The training family of `wormopt pretrain` (wormopt/config/problem_family.py; docs/design.md says why each range).
# Every range is inclusive [min, max]; min = max fixes a value.
name: default
n_segments: [8, 32]         # N
budget: []                  # empty: budget_fraction decides k
budget_fraction: [0.15, 0.5] # k = round(fraction x N), within 1..free segments
masked: [0, 2]              # how many segments are masked ...
mask_layout: uniform        # ... anywhere (uniform), contiguous anywhere (block) or contiguous in the middle (central)
waves: [0.75, 2.25]         # waves per body, w = dphi N / (2 pi); 1 is the model's default gait at every N
waves_values: []            # if set, w is one of these instead
f: [1.335, 1.335]           # gait frequency [Hz], fixed at docs/model.md's value
a: [0.3, 0.3]               # deformation coefficient [-], fixed
mu: []                      # dynamics.mu range; empty = the model's
beta: []                    # dynamics.beta range; empty = the model's
