# @package _global_
# beyond the paper: the policy also sees the measured centreline speed (17 inputs); alpha = 0.30,
# training seed 1, with the cheaper protocol (train=fast).
defaults:
  - /schema/variant/default@variant
  - override /train: fast
  - _self_

variant:
  name: a030_flowobs_fast_s1                 # this file's name; its run is stress_a030_flowobs_fast_s1
  about: "alpha = 0.30, sees the measured centreline speed, training seed 1, the cheaper protocol (train=fast)"
controller:
  alpha: 0.3
  gate: true
  observe_flow: true
train:
  seed: 1
  dir: runs/train/stress_${variant.name}   # one name per trained run
