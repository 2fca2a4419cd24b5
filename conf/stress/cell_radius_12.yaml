# @package _global_
# The true cell has radius 12 px; every controller still believes the nominal 10 px.
defaults:
  - /schema/stress/default@stress
  - _self_

stress:
  axis: cell_radius
  level: 12.0
simulator:
  cell_radius: 12.0
controller:
  model:
    cell_radius: 10.0
