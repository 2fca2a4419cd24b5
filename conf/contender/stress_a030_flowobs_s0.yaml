# @package _global_
# The stress-trained ResRL-MPC of +variant=a030_flowobs_s0 (experiment=stress_training), run from its shipped
# copy: make ship-stress-policy copies the finished policy of its train.dir into the package
# under this name (python -m micropush.learn.ship --contender reads the name here).
defaults:
  - /variant: a030_flowobs_s0
  - override /controller: resrl
controller:
  policy: resrl_clover_a030_stress_flowobs
