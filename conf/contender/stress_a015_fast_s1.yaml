# @package _global_
# Variant a015_fast_s1's trained run (experiment=stress_training), from its shipped copy (make
# ship-stress-policy). A trained run has one name, stress_<variant>: its train.dir, this contender
# and its shipped policy.
defaults:
  - /schema/contender/default@contender
  - /variant: a015_fast_s1
  - override /controller: resrl
  - _self_

contender:
  name: stress_a015_fast_s1
  about: "variant a015_fast_s1's trained run, from its shipped copy: alpha = 0.15, training seed 1, the cheaper protocol (train=fast)"
  label: "ResRL-MPC, stress training (a=0.15), train=fast"   # how the stress tables and figures name its method
  order: 110   # its method's place in them (and its colour)
controller:
  policy: stress_${variant.name}   # the run's one name
