# @package _global_
# stress-trained ResRL-MPC, alpha = 0.30, training seed 0, with the cheapest protocol (train=lean).
defaults:
  - /schema/variant/default@variant
  - override /train: lean
  - _self_

variant:
  name: a030_lean_s0                 # this file's name; its run is stress_a030_lean_s0
  about: "alpha = 0.30, training seed 0, the cheapest protocol (train=lean)"
controller:
  alpha: 0.3
  gate: true
  observe_flow: false
train:
  seed: 0
  dir: runs/train/stress_${variant.name}   # one name per trained run
