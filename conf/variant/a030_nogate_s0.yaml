# @package _global_
# ablation: no contact gate, the residual also acts while approaching and going round.
defaults:
  - /schema/variant/default@variant
  - _self_

variant:
  name: a030_nogate_s0                 # this file's name; its run is stress_a030_nogate_s0
  about: "alpha = 0.30, no contact gate, training seed 0, the paper's protocol (train=sac)"
controller:
  alpha: 0.3
  gate: false
  observe_flow: false
train:
  seed: 0
  dir: runs/train/stress_${variant.name}   # one name per trained run
