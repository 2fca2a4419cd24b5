# @package _global_
# The paper's nominal MPC (flow_model: none), the residual's base.
defaults:
  - override /controller: mpc
