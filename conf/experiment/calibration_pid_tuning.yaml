# @package _global_
# The sim-to-real recipe's PID (make calibration-pid-tuning): the PID's own parameters tuned as
# experiment=pid_tuning tunes them, on the calibrated plant (simulator=rig_calibrated: its model
# believes the fitted mobility ratio and flow couplings) with the fitted gain and latency drawn from
# their intervals at every episode. The best trial ships as conf/controller/pid_rig.yaml.
defaults:
  - pid_tuning
  - override /simulator: rig_calibrated
  - override /task: rig_calibrated_validation

hydra:
  sweep:
    dir: runs/calibration_pid_tuning
  sweeper:
    study_name: pid_rig
    n_trials: 40
