# wormopt's primary config. The typed schema (wormopt/config/schema.py) holds docs/model.md's defaults;
# the groups below choose presets and every key can be overridden: dynamics.k=300 mask=center5 budget=3
defaults:
  - wormopt_schema
  - dynamics: earthworm
  - gait: one_wave
  - sim: default
  - mask: none
  - env: study
  - reward: study
  - ppo: paper
  - method: ppo
  - target: study      # calibrate: the measured velocities (conf/target/NAME.yaml, also ./conf/target/)
  - calibrate: default
  - problems: default  # pretrain: the family of design problems (conf/problems/NAME.yaml)
  - codesign: default  # codesign: design variables, their box, the method
  - override hydra/launcher: joblib  # sweeps run locally in parallel, one job per core
  - override hydra/sweeper: planned  # the basic sweeper without a second check of the planned jobs
  - _self_

seed: 0

hydra:
  searchpath:
    - file://conf  # ./conf in the working directory: your own target/NAME.yaml and presets
  job:
    chdir: false
  run:
    # one directory per run; the random suffix keeps concurrent runs in the same second apart
    dir: runs/${hydra.job.name}/${now:%Y%m%d-%H%M%S}-${wormopt_uid:}
  sweep:
    dir: runs/sweep/${now:%Y%m%d-%H%M%S}-${wormopt_uid:}
    subdir: ${hydra.job.num}
