# Contact-aware pushing MPC (model.md section 7): cvxpy problem built once (DPP), Clarabel each step.
# Tuned with the same protocol as the PID: grids over 10 seeds x 3 curves under the paper's flow,
# the final choice checked on 20 seeds x 3 curves (60/60 successes, mean times 23.9 / 29.5 /
# 29.3 s on circle / clover / square). Grids: horizon {6,10} x model_dt {1/60, 0.05 s} x
# weight_robot {0.2,1}: 24-29/30, no clear winner, so the shortest model (H = 10 at the control
# rate) was kept; aim_distance {0,5,10} x weight_robot {0.2,0.5} x weight_smooth {1e-3,1e-2}:
# aiming 5 px along the path was fastest, 10 px misses waypoints (2-3/30), a smoother 1e-2 loses
# 3-7 episodes; the remaining losses were truncations orbiting a waypoint the cell had slid past,
# which the going-back reference (return_gain {3,10,20}: 27, 30, 29/30; 60/60 at 10) removes.
# Finally H = 6 with Clarabel tolerances 1e-6 (59/60 under flow, 60/60 without) was taken over
# H = 10 at 1e-8 (60/60): the same within seed noise, and it halves the solve (0.5 vs 1.0 ms).
# Since the condensed fast path (a 3x cheaper solve), the tolerance is 1e-8: its plans are within
# 5e-3 px/s of the exact optimum, where 1e-6 left up to 8e-2 (1,000 stress-flow states).
defaults:
  - /schema/controller/mpc@_here_
  - _self_

_target_: micropush.control.mpc.MPCController
# model: the nominal model (radii, v_max of the cone |u_t| <= v_max, mobility weights, flow
# couplings, channel, dt) is the plant's (simulator.*, flow.*) unless controller.model.<key> is set
tuned_dt: 0.016666666666666666  # s: the control step the values below were tuned at (60 Hz); at another step the
                                # gains (PID) or horizon and model step (MPC) follow it by one rule (docs/model.md 7b)
horizon: 6                # H model steps (0.1 s)
model_dt: 0.016666666666666666  # s per model step
weight_cell: 1.0          # cell tracking of the reference, per px^2
weight_robot: 0.5         # robot kept at p_c - (a_r + a_c) d (push) or at the way round, per px^2
weight_effort: 1.0e-4     # per (px/s)^2
weight_smooth: 1.0e-3     # command change, per (px/s)^2
v_ref: 40.0               # cell reference speed when aligned, px/s (the head-on 0.8 v_max)
path_points: 6            # waypoints ahead the reference runs along
aim_distance: 5.0         # push direction d aims at the path this far from the cell, px
return_gain: 10.0         # going back to a waypoint the cell slid past: reference speed <= gain * distance, 1/s
gate_deg: 20.0            # reference speed full below gate/2, zero at the gate, deg
orbit_angle_deg: 40.0     # beyond this misalignment the robot goes round the cell, deg
clearance: 4.0            # surface gap of the way round, px
orbit_step_deg: 40.0      # arc look-ahead on the way round, deg
contact_gap: 1.5          # sensed gap below which it reports contact and pushes, px
flow_model: none          # none: the paper's nominal MPC; measured: uses the measured centreline speed
delay_aware: false        # true: its last simulator.latency_steps commands are fixed inputs of its prediction (model.md 7b)
fast_path: true           # direct Clarabel on the condensed problem (same problem as the cvxpy one, ~20x faster)
solver_max_iter: 50       # Clarabel iterations; typical solves take about 10
solver_tol: 1.0e-8        # Clarabel gap and feasibility tolerances (plan within ~5e-3 px/s of the optimum)
fallback:                 # the PID it falls back to once no plan is left (its gate and way round are the MPC's)
  v_push: 50.0            # px/s
  kp: 15.0                # 1/s
  ki: 2.0                 # 1/s^2
  kd: 0.3
  integral_limit: 2.0     # px s
  orbit_gain: 10.0        # 1/s
