# rig_calibrated: the plant fitted by python -m micropush.calibrate to 5 recording(s)
# (18000 frames at 60 fps; report: runs/calibration_fit/fit).
# latency_steps counts frames of the recordings: use it at their frame rate.
defaults:
  - default
  - _self_

gain_factor: 1.196304  # 95% [1.185, 1.206], nominal 1
tau_act: 0.080823  # 95% [0.07907, 0.08273], nominal 0.05
latency_steps: 1  # 95% [1, 1], nominal 0
mobility_ratio: 0.348609  # 95% [0.33, 0.3658], nominal 0.25
flow_coupling_robot: 0.586957  # 95% [0.5635, 0.6124], nominal 0.5
flow_coupling_cell: 1.026524  # 95% [0.9933, 1.062], nominal 1
mu_kinetic: 0.170459  # 95% [0.1133, 0.2], nominal 0.1
robot_radius: 7.0  # the recordings' sidecar
cell_radius: 10.0  # the recordings' sidecar
