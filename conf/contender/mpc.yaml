# @package _global_
# The paper's nominal MPC (flow_model: none), the residual's base.
defaults:
  - /schema/contender/default@contender
  - override /controller: mpc
  - _self_

contender:
  name: mpc
  about: "the paper's nominal MPC (flow_model: none), the residual's base"
  label: "MPC"   # how the stress tables and figures name its method
  order: 20   # its method's place in them (and its colour)
