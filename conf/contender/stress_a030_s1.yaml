# @package _global_
# The stress-trained ResRL-MPC of +variant=a030_s1 (experiment=stress_training): its policy.pt in train.dir.
defaults:
  - /variant: a030_s1
  - override /controller: resrl
controller:
  policy: ${train.dir}/policy.pt
