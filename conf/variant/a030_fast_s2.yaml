# @package _global_
# stress-trained ResRL-MPC, alpha = 0.30, training seed 2, with the cheaper protocol (train=fast).
defaults:
  - override /train: fast
controller:
  alpha: 0.3
  gate: true
  observe_flow: false
train:
  seed: 2
  dir: runs/train/stress_a030_fast_s2
