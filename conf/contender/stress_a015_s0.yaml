# @package _global_
# Variant a015_s0's trained run (experiment=stress_training), from its shipped copy (make
# ship-stress-policy). A trained run has one name, stress_<variant>: its train.dir, this contender
# and its shipped policy.
defaults:
  - /schema/contender/default@contender
  - /variant: a015_s0
  - override /controller: resrl
  - _self_

contender:
  name: stress_a015_s0
  about: "variant a015_s0's trained run, from its shipped copy: alpha = 0.15, training seed 0, the paper's protocol (train=sac)"
  label: "ResRL-MPC, stress training (a=0.15)"   # how the stress tables and figures name its method
  order: 70   # its method's place in them (and its colour)
controller:
  policy: stress_${variant.name}   # the run's one name
