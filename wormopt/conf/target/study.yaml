# The study's Tables 3 and 4 (paper.md; docs/model.md §7): constraint -> published velocity and pattern words.
# Their one home: the report's study columns read these rows (wormopt/report/study.py).
# side is our reading of the words for the pattern check: posterior = mean active segment behind the
# middle (bias > 0), anterior = bias < 0, central = |bias| <= 0.1 (wormopt/model/configuration.py).
name: study
rows:
  # Table 3: exactly k active actuators
  - {budget: 1, velocity_mps: 0.012, pattern: "posterior segment only", side: posterior}
  - {budget: 3, velocity_mps: 0.035, pattern: "clustered in posterior-central region", side: posterior}
  - {budget: 5, velocity_mps: 0.068, pattern: "symmetric around centre, posterior bias", side: posterior}
  - {budget: 7, velocity_mps: 0.095, pattern: "nearly full, minor anterior gaps", side: posterior}
  - {budget: 10, velocity_mps: 0.112, pattern: "all except one anterior segment", side: posterior}
  - {budget: 11, velocity_mps: 0.120, pattern: "full activation", side: central}
  # Table 4: masked segments, any number of actuators
  - {mask: [], name: "mask=none", velocity_mps: 0.120, pattern: "full activation", side: central}
  - {mask: [6, 7], velocity_mps: 0.098, pattern: "posterior clusters with anterior fill", side: posterior}
  - {mask: [5, 6, 7], velocity_mps: 0.085, pattern: "strong posterior priority", side: posterior}
  - {mask: [4, 5, 6, 7, 8], velocity_mps: 0.070, pattern: "extreme posterior activation", side: posterior}
