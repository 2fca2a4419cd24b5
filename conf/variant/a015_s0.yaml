# @package _global_
# the same at the paper's alpha = 0.15 (does a larger bound matter under stronger flow?).
controller:
  alpha: 0.15
  gate: true
  observe_flow: false
train:
  seed: 0
  dir: runs/train/stress_a015_s0
