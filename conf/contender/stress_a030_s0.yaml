# @package _global_
# The stress-trained ResRL-MPC of +variant=a030_s0 (experiment=stress_training). Its policy is
# shipped (make ship-stress-policy copied its train.dir's final policy.pt), so this contender runs
# on a fresh clone; the other stress_* contenders read the policy.pt in their train.dir.
defaults:
  - /variant: a030_s0
  - override /controller: resrl
controller:
  policy: resrl_clover_a030_stress
