# @package _global_
# The PID given the same chance as the MPC under stress: its own parameters tuned under the stress
# training's randomisation (flow scale ~ U[1, 2.5] and the training resets, at every episode), on
# clover, on validation seeds 1000-1049 (never the test seeds 0-19), by the same Optuna study as
# experiment=mpc_tuning: the seeded TPE sampler, 100 trials, the same objective
# (micropush.jobs.eval.objective). The best parameters are written to
# <sweep dir>/optimization_results.yaml; conf/controller/pid_stress.yaml ships them.
#   python -m micropush.run experiment=pid_tuning                      (hydra.sweeper.n_trials)
defaults:
  - override /controller: pid
  - override /curve: clover
  - override /task: stress_validation
  - override /hydra/sweeper: optuna
  - override /hydra/sweeper/sampler: tpe

mode: eval
eval:
  episodes: 50
  seed: 1000
  trace: false
  progress: false

hydra:
  mode: MULTIRUN
  sweep:
    dir: runs/pid_tuning
    subdir: ${hydra.job.num}
  sweeper:
    direction: maximize
    study_name: pid_stress
    n_trials: 100              # the MPC's budget (experiment=mpc_tuning)
    n_jobs: 2
    sampler:
      seed: 0
    params:                    # around the paper-flow tuning of conf/controller/pid.yaml
      controller.v_push: interval(20.0, 50.0)
      controller.kp: tag(log, interval(4.0, 40.0))
      controller.ki: interval(0.0, 10.0)
      controller.kd: interval(0.0, 1.0)
      controller.gate_deg: interval(10.0, 40.0)
      controller.orbit_angle_deg: interval(25.0, 60.0)
      controller.clearance: interval(1.0, 8.0)
