# @package _global_
# the same at the paper's alpha = 0.15 (does a larger bound matter under stronger flow?).
defaults:
  - /schema/variant/default@variant
  - _self_

variant:
  name: a015_s0                 # this file's name; its run is stress_a015_s0
  about: "alpha = 0.15, training seed 0, the paper's protocol (train=sac)"
controller:
  alpha: 0.15
  gate: true
  observe_flow: false
train:
  seed: 0
  dir: runs/train/stress_${variant.name}   # one name per trained run
