# @package _global_
# The command applied at step k is the one computed at k - 2 (2 x 1/60 s of vision-to-coil delay).
defaults:
  - /schema/stress/default@stress
  - _self_

stress:
  axis: latency
  level: 2.0
simulator:
  latency_steps: 2
controller:
  model:
    latency_steps: 0   # the belief stays the nominal plant's (a delay-aware MPC holds none)
