# POSS / GSEMO (Qian, Yu, Zhou 2015): Pareto archive of (score up, active segments down), every budget in one run.
# With a budget k only sizes below 2k are kept; the answer is the best with exactly k; front.csv has every size.
name: poss
max_evaluations: 100   # same cap as random; the configurations of other sizes are charged too
poss:
  iterations: 100000   # offspring at most; max_evaluations ends the run first
  patience: 1000       # consecutive offspring without a new configuration (free): converged, stop
