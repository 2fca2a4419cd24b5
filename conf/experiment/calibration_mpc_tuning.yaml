# @package _global_
# The sim-to-real recipe's MPC (make calibration-mpc-tuning): the MPC's own parameters tuned as
# experiment=mpc_tuning tunes them, on the calibrated plant (simulator=rig_calibrated: its model
# believes the fitted mobility ratio and flow couplings) with the fitted gain and latency drawn from
# their intervals at every episode. The best trial ships as conf/controller/mpc_rig.yaml.
defaults:
  - mpc_tuning
  - override /simulator: rig_calibrated
  - override /task: rig_calibrated_validation

hydra:
  sweep:
    dir: runs/calibration_mpc_tuning
  sweeper:
    study_name: mpc_rig
    n_trials: 40
