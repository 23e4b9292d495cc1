# The oracle as a method: every allowed configuration, in the oracle's order, its cost counted.
name: exhaustive
max_evaluations: 100000  # above 2^11 = 2048, the whole unconstrained space of the study's worm
