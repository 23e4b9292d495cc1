# Variant: non-activated segments carry no actuator force (spring and damper only).
defaults:
  - earthworm
  - _self_
inactive: passive
