# @package _global_
# Variant a030_flowobs_tuned_lean_s1's trained run (experiment=stress_training), from its shipped
# copy (make ship-stress-policy). A trained run has one name, stress_<variant>: its train.dir, this
# contender and its shipped policy.
defaults:
  - /schema/contender/default@contender
  - /variant: a030_flowobs_tuned_lean_s1
  - override /controller: resrl
  - _self_

contender:
  name: stress_a030_flowobs_tuned_lean_s1
  about: "variant a030_flowobs_tuned_lean_s1's trained run, from its shipped copy: alpha = 0.30, on the stress-tuned MPC, sees the measured centreline speed, training seed 1, the cheapest protocol (train=lean)"
  label: "sees the flow, on the tuned MPC (a=0.30), train=lean"   # how the stress tables and figures name its method
  order: 150   # its method's place in them (and its colour)
controller:
  policy: stress_${variant.name}   # the run's one name
