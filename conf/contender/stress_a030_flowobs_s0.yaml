# @package _global_
# The stress-trained ResRL-MPC of +variant=a030_flowobs_s0 (experiment=stress_training): its policy.pt in train.dir.
defaults:
  - /variant: a030_flowobs_s0
  - override /controller: resrl
controller:
  policy: ${train.dir}/policy.pt
