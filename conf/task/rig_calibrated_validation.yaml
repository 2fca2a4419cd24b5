# The calibrated plant's episodes for tuning (experiment=calibration_mpc_tuning, calibration_pid_tuning):
# the training resets, and at every episode the plant quantities drawn from their 95% calibration
# intervals (conf/simulator/rig_calibrated.yaml, analysis/results/calibration/fit.json); validation
# seeds 1000 and up, never the test seeds 0-19.
defaults:
  - stress_validation
  - _self_

plant_ranges:
  flow_scale: [1.0, 1.0]          # the paper's flow: the recordings measure it, the fit does not scale it
  latency_steps: [1, 1]           # the latency's interval
  gain_factor: [1.190, 1.210]     # the gain's interval (fit.json: [1.1899, 1.2104])
