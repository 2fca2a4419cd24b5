# @package _global_
# Variant a030_lean_s1's trained run (experiment=stress_training), from its shipped
# copy (make ship-stress-policy). A trained run has one name, stress_<variant>: its train.dir, this
# contender and its shipped policy.
defaults:
  - /schema/contender/default@contender
  - /variant: a030_lean_s1
  - override /controller: resrl
  - _self_

contender:
  name: stress_a030_lean_s1
  about: "variant a030_lean_s1's trained run, from its shipped copy: alpha = 0.30, training seed 1, the cheapest protocol (train=lean)"
  label: "ResRL-MPC, stress training (a=0.30), train=lean"   # how the stress tables and figures name its method
  order: 170   # its method's place in them (and its colour)
controller:
  policy: stress_${variant.name}   # the run's one name
