# @package _global_
# the same, training seed 2.
controller:
  alpha: 0.3
  gate: true
  observe_flow: false
train:
  seed: 2
  dir: runs/train/stress_a030_s2
