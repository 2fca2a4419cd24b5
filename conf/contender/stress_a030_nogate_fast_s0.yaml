# @package _global_
# Variant a030_nogate_fast_s0's trained run (experiment=stress_training), from its shipped copy (make
# ship-stress-policy). A trained run has one name, stress_<variant>: its train.dir, this contender
# and its shipped policy.
defaults:
  - /schema/contender/default@contender
  - /variant: a030_nogate_fast_s0
  - override /controller: resrl
  - _self_

contender:
  name: stress_a030_nogate_fast_s0
  about: "variant a030_nogate_fast_s0's trained run, from its shipped copy: alpha = 0.30, no contact gate, training seed 0, the cheaper protocol (train=fast)"
  label: "no contact gate (a=0.30), train=fast"   # how the stress tables and figures name its method
  order: 120   # its method's place in them (and its colour)
controller:
  policy: stress_${variant.name}   # the run's one name
