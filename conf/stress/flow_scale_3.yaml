# @package _global_
# The paper's time-varying flow with its bounds and noise x3 (flow.scale; paired per seed).
defaults:
  - /schema/stress/default@stress
  - _self_

stress:
  axis: flow_scale
  level: 3.0
flow:
  scale: 3.0
