# @package _global_
# The nominal MPC tuned at the rig's conditions: experiment=mpc_tuning's Optuna study (the same 100
# trials, TPE seed 0, validation seeds 1000-1049, objective and parameter ranges) with the camera in
# the loop at 24 fps, its delay predictor on, and the latency drawn from 0-3 frames per episode
# under the stress flows (task=rig_validation). The best parameters:
# <sweep dir>/optimization_results.yaml. About 77 s of one core a trial (2.1 h in all).
#   python -m micropush.run experiment=rig_mpc_tuning
defaults:
  - mpc_tuning
  - override /sensing: camera
  - override /task: rig_validation

sensing:
  frame_rate: 24.0

hydra:
  sweep:
    dir: runs/rig_mpc_tuning
  sweeper:
    study_name: mpc_rig
