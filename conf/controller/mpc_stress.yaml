# The nominal MPC with its own parameters tuned under the stress training's randomisation, so that
# it gets the chance the stress-trained residual gets: experiment=mpc_tuning (make mpc-tuning), 100
# Optuna trials (TPE, seed 0) on clover, validation seeds 1000-1049, flow scale ~ U[1, 2.5] and the
# training resets at every episode; the best trial (tables/mpc_tuning.md, rank 1; success 0.70 on
# those 50 episodes). Every other value is conf/controller/mpc.yaml's (the paper-flow tuning).
defaults:
  - mpc
  - _self_

aim_distance: 3.176563100813154           # push direction d aims at the path this far from the cell, px (mpc: 5)
weight_robot: 0.24369778728425834         # robot kept at the push point or the way round, per px^2 (mpc: 0.5)
weight_smooth: 0.00031960597701826657     # command change, per (px/s)^2 (mpc: 1e-3)
v_ref: 46.15762009000716                  # cell reference speed when aligned, px/s (mpc: 40)
return_gain: 6.480273180502534            # going back to a waypoint the cell slid past, 1/s (mpc: 10)
gate_deg: 31.693613794210023              # reference speed full below gate/2, zero at the gate, deg (mpc: 20)
orbit_angle_deg: 39.07494570077692        # beyond this misalignment the robot goes round the cell, deg (mpc: 40)
