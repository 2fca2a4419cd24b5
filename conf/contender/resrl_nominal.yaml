# @package _global_
# The shipped ResRL-MPC (alpha = 0.15), trained under the paper's flow only (controller=resrl's default policy).
defaults:
  - override /controller: resrl
