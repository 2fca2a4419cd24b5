# @package _global_
# The true cell has radius 8 px; every controller still believes the nominal 10 px.
defaults:
  - /schema/stress/default@stress
  - _self_

stress:
  axis: cell_radius
  level: 8.0
simulator:
  cell_radius: 8.0
controller:
  model:
    cell_radius: 10.0
