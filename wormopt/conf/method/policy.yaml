# A pretrained placement policy designs the problem (wormopt pretrain; docs/design.md): its greedy choice first,
# then the most probable configurations by a beam over its probabilities, a swap descent from the best, then
# samples from it.
name: policy
max_evaluations: 32    # the regime it is built for: a handful of evaluations per new problem
policy: null           # a finished pretraining run directory (or its model.zip); null = the policy shipped in wormopt
design:
  beam: 8              # configurations the beam keeps per step (its most probable complete ones are evaluated in order)
  patience: 200        # consecutive samples already evaluated that end the run (converged)
  finetune_after: 0    # evaluations spent before each batch of samples fine-tunes a copy of the policy (0: from
                       # the first batch of samples; -1: never; docs/design.md has the measurement)
  lr: 0.01             # Adam's learning rate of the fine-tune (one REINFORCE step per batch of 8 samples)
  local_search: true   # after the beam, a swap descent from its best before sampling
  swap_order: adjacent # the descent's order: policy (most probable swaps first, a batch at a time), adjacent (as
                       # policy, but first the swaps that move a run's end next to a run) or all (greedy's)
  swap_batch: 8        # swap_order=policy or adjacent: swaps evaluated per step, the best improving one taken
  pattern: true        # after an improving swap of the descent, the same swap a segment further first, alone
  reheat: 1.0          # after a batch of samples with nothing new, the sampling temperature times this (1: never)
