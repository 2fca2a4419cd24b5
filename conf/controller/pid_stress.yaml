# The PID with its own parameters tuned under the stress training's randomisation, given the chance
# the MPC (mpc_stress) and the stress-trained residual get: experiment=pid_tuning (make pid-tuning),
# the MPC's Optuna study (TPE, seed 0, 100 trials) on clover, validation seeds 1000-1049, flow scale
# ~ U[1, 2.5] and the training resets at every episode; the best trial (tables/pid_tuning.md, rank
# 1). Every other value is conf/controller/pid.yaml's (the paper-flow tuning).
defaults:
  - pid
  - _self_

v_push: 44.28306316913695                 # feed-forward push speed when aligned, px/s (pid: 50)
kp: 12.341300805647753                    # push-point error gain, 1/s (pid: 15)
ki: 0.006903602320940783                  # integral gain, 1/s^2 (pid: 2)
kd: 0.5235555671275963                    # gain on the robot-cell relative velocity (pid: 0.3)
gate_deg: 21.548847024252435              # push feed-forward full below gate/2, zero at the gate, deg (pid: 20)
orbit_angle_deg: 47.05981302990443        # beyond this misalignment the robot goes round the cell, deg (pid: 40)
clearance: 2.4775639247332606             # surface gap of the way round, px (pid: 4)
