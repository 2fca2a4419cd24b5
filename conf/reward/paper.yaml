# The shaped reward of the paper's Sec. IV-C (Tab. IV) [paper]; micropush/learn/reward.py computes it.
defaults:
  - /schema/reward/paper@_here_
  - _self_

progress: 5.0             # w_prog, per px of approach to the active waypoint
waypoint: 3.0             # w_wp, per waypoint advanced
track: 0.12               # w_track, per px of |CTE|
time: 0.002               # w_time, per step
residual: 0.005           # w_du, per (|du| / v_max)^2
residual_smooth: 0.002    # w_dus, per (|du - du_prev| / v_max)^2
success: 8.0              # r_succ, at success
failure: 2.0              # r_fail, at failure
