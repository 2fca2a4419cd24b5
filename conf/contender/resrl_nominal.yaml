# @package _global_
# The shipped ResRL-MPC (alpha = 0.15), trained under the paper's flow only (controller=resrl's default policy).
defaults:
  - /schema/contender/default@contender
  - override /controller: resrl
  - _self_

contender:
  name: resrl_nominal
  about: "the shipped ResRL-MPC (alpha = 0.15), trained under the paper's flow only (controller=resrl's default policy)"
  label: "ResRL-MPC, nominal training (a=0.15, shipped)"   # how the stress tables and figures name its method
  order: 50   # its method's place in them (and its colour)
