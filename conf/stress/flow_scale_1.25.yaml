# @package _global_
# The paper's time-varying flow with its bounds and noise x1.25 (flow.scale; paired per seed).
defaults:
  - /schema/stress/default@stress
  - _self_

stress:
  axis: flow_scale
  level: 1.25
flow:
  scale: 1.25
