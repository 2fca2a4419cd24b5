# @package _global_
# The paper's conditions: no stress (the reference row of every axis).
defaults:
  - /schema/stress/default@stress
  - _self_

stress:
  axis: nominal
  level: 1.0
