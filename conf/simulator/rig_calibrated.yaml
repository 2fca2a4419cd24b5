# rig_calibrated: the plant fitted by python -m micropush.calibrate to 5 recording(s)
# (18000 frames at 60 fps; report: runs/calibration/fit).
# latency_steps counts frames of the recordings: use it at their frame rate.
defaults:
  - default
  - _self_

gain_factor: 1.195576  # 95% [1.188, 1.201], nominal 1
tau_act: 0.081426  # 95% [0.08, 0.08297], nominal 0.05
latency_steps: 1  # 95% [1, 1], nominal 0
mobility_ratio: 0.338806  # 95% [0.3215, 0.3516], nominal 0.25
flow_coupling_robot: 0.614317  # 95% [0.59, 0.6444], nominal 0.5
flow_coupling_cell: 0.96642  # 95% [0.9305, 0.992], nominal 1
mu_kinetic: 0.065025  # 95% [0.04266, 0.07343], nominal 0.1
robot_radius: 7.0  # the recordings' sidecar
cell_radius: 10.0  # the recordings' sidecar
