# The MPC with its own parameters tuned for the calibrated plant (the calibration study's recipe):
# experiment=calibration_mpc_tuning (make calibration-mpc-tuning), 40 Optuna trials (TPE, seed 0) on
# clover, validation seeds 1000-1049, simulator=rig_calibrated with the fitted gain and latency drawn
# from their intervals at every episode and the training resets; the best trial (trial 25: success 0.38 on
# those 50 episodes; analysis/results/calibration/mpc_tuning.csv). Every other value is
# conf/controller/mpc.yaml's (the paper-flow tuning).
defaults:
  - mpc
  - _self_

aim_distance: 5.261534983653997           # push direction d aims at the path this far from the cell, px (mpc: 5)
weight_robot: 0.492573833804787           # robot kept at the push point or the way round, per px^2 (mpc: 0.5)
weight_smooth: 0.00016595046231433912     # command change, per (px/s)^2 (mpc: 1e-3)
v_ref: 42.381671616171374                 # cell reference speed when aligned, px/s (mpc: 40)
return_gain: 18.65196012764089            # going back to a waypoint the cell slid past, 1/s (mpc: 10)
gate_deg: 28.814741961981333              # reference speed full below gate/2, zero at the gate, deg (mpc: 20)
orbit_angle_deg: 29.76617520480786        # beyond this misalignment the robot goes round the cell, deg (mpc: 40)
