# @package _global_
# The stress-trained ResRL-MPC of +variant=a030_fast_s0 (the cheaper protocol, train=fast), run from
# its shipped copy (make ship-stress-policy).
defaults:
  - /variant: a030_fast_s0
  - override /controller: resrl
controller:
  policy: resrl_clover_a030_stress_fast_s0
