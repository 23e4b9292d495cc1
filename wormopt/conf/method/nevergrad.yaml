# Nevergrad's optimisers, ask/tell, one Choice {0,1} per free segment; a proposal with the wrong number of active
# segments is repaired to exactly k (deterministically per proposal) and the repair told its score.
name: nevergrad
max_evaluations: 100          # same cap as random; also the budget nevergrad plans with (NGOpt picks by it)
nevergrad:
  optimizer: DiscreteOnePlusOne  # or PortfolioDiscreteOnePlusOne, NGOpt: any name in nevergrad's registry
  patience: 100               # consecutive repeated proposals (free, but nothing new): converged, stop
  lamarckian: true            # the repair is told as a candidate of its own; false: the proposal as asked is
