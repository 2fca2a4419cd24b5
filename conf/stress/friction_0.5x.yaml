# @package _global_
# Contact friction x0.5: mu_static 0.1, mu_kinetic 0.05 (nominal 0.2, 0.1; no controller models friction).
defaults:
  - /schema/stress/default@stress
  - _self_

stress:
  axis: friction
  level: 0.5
simulator:
  mu_static: 0.1
  mu_kinetic: 0.05
