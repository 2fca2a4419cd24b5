# @package _global_
# beyond the paper: the policy also sees the measured centreline speed (17 inputs).
controller:
  alpha: 0.3
  gate: true
  observe_flow: true
train:
  seed: 0
  dir: runs/train/stress_a030_flowobs_s0
