# The PID with the drift observer's estimate fed forward (drift_feedforward: it adds the flow's drift
# on the cell less its drift on the robot), its own parameters tuned as pid_stress's were:
# experiment=pid_observed_tuning (make pid-observed-tuning), the same Optuna study (TPE, seed 0, 100
# trials) on clover, validation seeds 1000-1049, flow scale ~ U[1, 2.5] and the training resets at
# every episode; the best trial (tables/pid_observed_tuning.md, rank 1). It reads the observer:
#   python -m micropush.run controller=pid_observed sensing.observe_drift=true
defaults:
  - pid
  - _self_

drift_feedforward: true
v_push: 44.16929570772337                 # feed-forward push speed when aligned, px/s (pid: 50)
kp: 10.111281481989119                    # push-point error gain, 1/s (pid: 15)
ki: 3.4233507496248397                    # integral gain, 1/s^2 (pid: 2)
kd: 0.7450934687175632                    # gain on the robot-cell relative velocity (pid: 0.3)
gate_deg: 27.36940728809062               # push feed-forward full below gate/2, zero at the gate, deg (pid: 20)
orbit_angle_deg: 29.546836033467567       # beyond this misalignment the robot goes round the cell, deg (pid: 40)
clearance: 2.4078556796775605             # surface gap of the way round, px (pid: 4)
