# @package _global_
# stress-trained ResRL-MPC, alpha = 0.30, training seed 0 (shipped as resrl_clover_a030_stress).
controller:
  alpha: 0.3
  gate: true
  observe_flow: false
train:
  seed: 0
  dir: runs/train/stress_a030_s0
