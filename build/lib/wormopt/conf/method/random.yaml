# Uniform allowed configurations without repetition: the baseline every other method must beat.
name: random
max_evaluations: 100   # about a fifth of budget 5's 462 configurations; raise it for wider spaces
random:
  batch_size: 16       # configurations per simulator call: batching is what makes the simulator fast
