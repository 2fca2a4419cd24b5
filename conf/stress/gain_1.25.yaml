# @package _global_
# Actuation gain mismatch: the robot rolls at 1.25 x the commanded speed (the controllers assume 1).
defaults:
  - /schema/stress/default@stress
  - _self_

stress:
  axis: gain
  level: 1.25
simulator:
  gain_factor: 1.25
