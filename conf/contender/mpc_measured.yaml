# @package _global_
# The flow-aware MPC: it reads the measured centreline speed (beyond the paper).
defaults:
  - /schema/contender/default@contender
  - override /controller: mpc_measured
  - _self_

contender:
  name: mpc_measured
  about: "the flow-aware MPC: it reads the measured centreline speed (beyond the paper)"
  label: "flow-aware MPC"   # how the stress tables and figures name its method
  order: 30   # its method's place in them (and its colour)
