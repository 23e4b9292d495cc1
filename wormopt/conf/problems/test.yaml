# A wider family for held-out tests (the design benchmark): N to 40, up to 3 masked segments, and two gaits
# (one and two waves per body) chosen per problem.
name: test
n_segments: [8, 40]
budget: []
budget_fraction: [0.15, 0.5]
masked: [0, 3]
mask_layout: uniform
waves: [1.0, 1.0]           # unused: waves_values is set
waves_values: [1.0, 2.0]
f: [1.335, 1.335]
a: [0.3, 0.3]
mu: []
beta: []
