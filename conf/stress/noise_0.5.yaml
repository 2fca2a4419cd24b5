# @package _global_
# Position sensing noise sigma_p = 0.5 px (nominal 0.25).
defaults:
  - /schema/stress/default@stress
  - _self_

stress:
  axis: noise
  level: 0.5
simulator:
  position_noise: 0.5
