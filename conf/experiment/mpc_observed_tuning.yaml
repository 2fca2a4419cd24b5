# @package _global_
# The MPC with the drift observer's estimate in its prediction model (controller.flow_model=
# observed, as the flow-aware MPC reads the measured speed), tuned as the stress-tuned MPC was:
# experiment=mpc_tuning's Optuna study (100 trials, TPE seed 0, validation seeds 1000-1049 under
# the stress randomisation, the same objective and ranges), with sensing.observe_drift=true. The
# best parameters: <sweep dir>/optimization_results.yaml.
#   python -m micropush.run experiment=mpc_observed_tuning
defaults:
  - mpc_tuning

sensing:
  observe_drift: true
controller:
  flow_model: observed

hydra:
  sweep:
    dir: runs/mpc_observed_tuning
  sweeper:
    study_name: mpc_observed
