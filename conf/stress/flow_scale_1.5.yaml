# @package _global_
# The paper's time-varying flow with its bounds and noise x1.5 (flow.scale; paired per seed).
defaults:
  - /schema/stress/default@stress
  - _self_

stress:
  axis: flow_scale
  level: 1.5
flow:
  scale: 1.5
