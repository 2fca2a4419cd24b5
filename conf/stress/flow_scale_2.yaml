# @package _global_
# The paper's time-varying flow with its bounds and noise x2 (flow.scale; paired per seed).
defaults:
  - /schema/stress/default@stress
  - _self_

stress:
  axis: flow_scale
  level: 2.0
flow:
  scale: 2.0
