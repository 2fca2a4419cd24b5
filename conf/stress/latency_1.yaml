# @package _global_
# The command applied at step k is the one computed at k - 1 (1 x 1/60 s of vision-to-coil delay).
defaults:
  - /schema/stress/default@stress
  - _self_

stress:
  axis: latency
  level: 1.0
simulator:
  latency_steps: 1
controller:
  model:
    latency_steps: 0   # the belief stays the nominal plant's (a delay-aware MPC holds none)
