# @package _global_
# the same, training seed 1.
controller:
  alpha: 0.3
  gate: true
  observe_flow: false
train:
  seed: 1
  dir: runs/train/stress_a030_s1
