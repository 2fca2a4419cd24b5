# rig_calibrated: the plant fitted by python -m micropush.calibrate to 5 recording(s)
# (18000 frames at 60 fps; report: runs/calibration_fit/fit).
# latency_steps counts frames of the recordings: use it at their frame rate.
defaults:
  - default
  - _self_

gain_factor: 1.199778  # 95% [1.19, 1.21], nominal 1
tau_act: 0.079881  # 95% [0.07817, 0.08138], nominal 0.05
latency_steps: 1  # 95% [1, 1], nominal 0
mobility_ratio: 0.342651  # 95% [0.3226, 0.3596], nominal 0.25
flow_coupling_robot: 0.591541  # 95% [0.5695, 0.6174], nominal 0.5
flow_coupling_cell: 1.033511  # 95% [1.003, 1.063], nominal 1
mu_kinetic: 0.153276  # 95% [0.1269, 0.1849], nominal 0.1
robot_radius: 7.0  # the recordings' sidecar
cell_radius: 10.0  # the recordings' sidecar
