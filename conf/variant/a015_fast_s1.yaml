# @package _global_
# stress-trained ResRL-MPC, alpha = 0.15, training seed 1, with the cheaper protocol (train=fast).
defaults:
  - /schema/variant/default@variant
  - override /train: fast
  - _self_

variant:
  name: a015_fast_s1                 # this file's name; its run is stress_a015_fast_s1
  about: "alpha = 0.15, training seed 1, the cheaper protocol (train=fast)"
controller:
  alpha: 0.15
  gate: true
  observe_flow: false
train:
  seed: 1
  dir: runs/train/stress_${variant.name}   # one name per trained run
