# @package _global_
# A steady flow of centreline speed 8 px/s along the channel axis (the paper's bound is 10.8).
defaults:
  - /schema/stress/default@stress
  - override /flow: constant
  - _self_

stress:
  axis: constant_flow
  level: 8.0
flow:
  speed: 8.0
