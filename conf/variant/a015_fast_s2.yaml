# @package _global_
# stress-trained ResRL-MPC, alpha = 0.15, training seed 2, with the cheaper protocol (train=fast).
defaults:
  - /schema/variant/default@variant
  - override /train: fast
  - _self_

variant:
  name: a015_fast_s2                 # this file's name; its run is stress_a015_fast_s2
  about: "alpha = 0.15, training seed 2, the cheaper protocol (train=fast)"
controller:
  alpha: 0.15
  gate: true
  observe_flow: false
train:
  seed: 2
  dir: runs/train/stress_${variant.name}   # one name per trained run
