# @package _global_
# ablation: no contact gate, the residual also acts while approaching and going round.
controller:
  alpha: 0.3
  gate: false
  observe_flow: false
train:
  seed: 0
  dir: runs/train/stress_a030_nogate_s0
