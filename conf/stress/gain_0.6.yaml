# @package _global_
# Actuation gain mismatch: the robot rolls at 0.6 x the commanded speed (the controllers assume 1).
defaults:
  - /schema/stress/default@stress
  - _self_

stress:
  axis: gain
  level: 0.6
simulator:
  gain_factor: 0.6
