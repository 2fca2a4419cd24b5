# @package _global_
# Contact friction x2: mu_static 0.4, mu_kinetic 0.2 (nominal 0.2, 0.1; no controller models friction).
defaults:
  - /schema/stress/default@stress
  - _self_

stress:
  axis: friction
  level: 2.0
simulator:
  mu_static: 0.4
  mu_kinetic: 0.2
