# @package _global_
# Position sensing noise sigma_p = 1.0 px (nominal 0.25).
defaults:
  - /schema/stress/default@stress
  - _self_

stress:
  axis: noise
  level: 1.0
simulator:
  position_noise: 1.0
