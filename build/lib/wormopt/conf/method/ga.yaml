# pymoo's GA, binary encoding, repair to exactly k active and no masked segment.
name: ga
max_evaluations: 100   # same cap as random
ga:
  pop_size: 20         # small: each generation costs up to pop_size new evaluations
  crossover_prob: 0.9  # pymoo's usual value
  mutation_prob: 0.2   # share of offspring mutated; each bit then flips with probability 1/N
  generations: 1000    # upper bound only: max_evaluations ends the run first
  patience: 5          # generations without a new configuration: the population has collapsed, stop
