# @package _global_
# A fair baseline under stress: the nominal MPC's own parameters tuned under the stress training's
# randomisation (flow scale ~ U[1, 2.5] and the training resets, at every episode), on clover (the
# residual's training curve), on validation seeds 1000-1049 (never the test seeds 0-19), by
# Hydra's Optuna sweeper (a seeded TPE sampler). Each trial is one evaluation job; its score is
# micropush.jobs.eval.objective (the success rate, ties broken by the mean CTE). The best parameters
# are written to <sweep dir>/optimization_results.yaml; conf/controller/mpc_stress.yaml ships them.
#   python -m micropush.run experiment=mpc_tuning                      (hydra.sweeper.n_trials)
defaults:
  - override /controller: mpc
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
    dir: runs/mpc_tuning
    subdir: ${hydra.job.num}
  sweeper:
    direction: maximize
    study_name: mpc_stress
    n_trials: 100              # about 30 s of one core each: about one fast-protocol training's CPU time
    n_jobs: 2
    sampler:
      seed: 0
    params:                    # around the paper-flow tuning of conf/controller/mpc.yaml
      controller.aim_distance: interval(0.0, 12.0)
      controller.weight_robot: tag(log, interval(0.1, 2.0))
      controller.weight_smooth: tag(log, interval(1.0e-4, 1.0e-2))
      controller.v_ref: interval(20.0, 50.0)
      controller.return_gain: interval(3.0, 20.0)
      controller.gate_deg: interval(10.0, 40.0)
      controller.orbit_angle_deg: interval(25.0, 60.0)
