# @package _global_
# The PID given the drift observer's estimate as feedforward (controller.drift_feedforward), tuned
# as the stress-tuned PID was: experiment=pid_tuning's Optuna study (100 trials, TPE seed 0,
# validation seeds 1000-1049 under the stress randomisation, the same objective and ranges), with
# sensing.observe_drift=true. The best parameters: <sweep dir>/optimization_results.yaml;
# conf/controller/pid_observed.yaml ships them (the classical controller with the information the
# flow-observing residual has, estimated instead of measured).
#   python -m micropush.run experiment=pid_observed_tuning
defaults:
  - pid_tuning

sensing:
  observe_drift: true
controller:
  drift_feedforward: true

hydra:
  sweep:
    dir: runs/pid_observed_tuning
  sweeper:
    study_name: pid_observed
