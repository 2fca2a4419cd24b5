# @package _global_
# The sim-to-real recipe's residual (make calibration-training): ResRL-MPC (alpha = 0.30, gated) on
# the paper's MPC, trained on the calibrated plant (simulator=rig_calibrated, so the MPC's model
# believes the fitted mobility ratio and flow couplings) with the fitted gain and latency drawn from
# their 95% intervals at every reset, with the cheapest protocol (train=lean), training seeds 0-2,
# three side by side.
# Each writes runs/train/rig_residual_s<seed>; the finished ones ship as micropush/policies/rig_residual_s<seed>.
#   python -m micropush.run experiment=calibration_training        (a rerun resumes each training)
defaults:
  - override /controller: resrl
  - override /simulator: rig_calibrated
  - override /curve: clover
  - override /flow: poiseuille
  - override /train: lean

mode: train
controller:
  alpha: 0.3
  gate: true
  observe_flow: false
train:
  final_eval: true
  resume: true
  progress: false
  randomize:                       # the calibration's intervals, as conf/task/rig_calibrated_validation.yaml has them
    flow_scale: [1.0, 1.0]
    latency_steps: [1, 1]
    gain_factor: [1.190, 1.210]
  dir: runs/train/rig_residual_s${train.seed}

hydra:
  mode: MULTIRUN
  launcher:
    n_jobs: 3
  sweep:
    dir: runs/calibration_training
    subdir: seed_${train.seed}
  sweeper:
    params:
      train.seed: 0,1,2
