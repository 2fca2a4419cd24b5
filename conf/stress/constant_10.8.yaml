# @package _global_
# A steady flow of centreline speed 10.8 px/s along the channel axis (the paper's bound is 10.8).
defaults:
  - /schema/stress/default@stress
  - override /flow: constant
  - _self_

stress:
  axis: constant_flow
  level: 10.8
flow:
  speed: 10.8
