# @package _global_
# The paper's flow whose direction also varies (flow=poiseuille_turning: +-45 deg, tau 1.2 s).
defaults:
  - /schema/stress/default@stress
  - override /flow: poiseuille_turning
  - _self_

stress:
  axis: turning_flow
  level: 1.0
