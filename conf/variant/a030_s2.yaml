# @package _global_
# the same, training seed 2.
defaults:
  - /schema/variant/default@variant
  - _self_

variant:
  name: a030_s2                 # this file's name; its run is stress_a030_s2
  about: "alpha = 0.30, training seed 2, the paper's protocol (train=sac)"
controller:
  alpha: 0.3
  gate: true
  observe_flow: false
train:
  seed: 2
  dir: runs/train/stress_${variant.name}   # one name per trained run
