# @package _global_
# The PID tuned at the rig's conditions: experiment=pid_tuning's Optuna study (the same 100 trials,
# TPE seed 0, validation seeds 1000-1049, objective and parameter ranges) with the camera in the
# loop at 24 fps, its delay predictor on, and the latency drawn from 0-3 frames per episode under
# the stress flows (task=rig_validation). The best parameters: <sweep dir>/optimization_results.yaml;
# conf/controller/pid_rig.yaml ships them. About 48 s of one core a trial (80 min in all).
#   python -m micropush.run experiment=rig_pid_tuning
defaults:
  - pid_tuning
  - override /sensing: camera
  - override /task: rig_validation

sensing:
  frame_rate: 24.0

hydra:
  sweep:
    dir: runs/rig_pid_tuning
  sweeper:
    study_name: pid_rig
