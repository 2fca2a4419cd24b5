# @package _global_
# The flow-aware MPC: it reads the measured centreline speed (beyond the paper).
defaults:
  - override /controller: mpc_measured
