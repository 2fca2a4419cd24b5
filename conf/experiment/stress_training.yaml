# @package _global_
# Does the residual help where the MPC breaks? ResRL-MPC trained on clover under a randomised
# plant (train.randomize below, drawn at every training reset and for the validation seeds 1000+,
# never for the test seeds 0-19), one job per conf/variant option, each with its own protocol
# (train=sac, fast or lean), alpha, gate, inputs, nominal MPC and training seed.
#   python -m micropush.run experiment=stress_training           (every variant, 2 at a time; hours)
#   python -m micropush.run experiment=stress_training +variant=a030_s0   (one of them)
# A rerun continues each training from its checkpoint (train.resume), then evaluates it.
defaults:
  - override /controller: resrl
  - override /curve: clover
  - override /flow: poiseuille

mode: train
train:
  final_eval: true
  resume: true
  randomize:
    flow_scale: [1.0, 2.5]   # the MPC loses episodes from 1.5x the paper's bounds (the robustness study)
    latency_steps: [0, 0]
    gain_factor: [1.0, 1.0]
  validation:                # where the MPC starts to fail: 4 cells x 12 seeds = 48 pairs (see validation.py)
    cells:
      - {curve: clover, flow_scale: 1.5}
      - {curve: clover, flow_scale: 2.0}
      - {curve: square, flow_scale: 1.5}
      - {curve: square, flow_scale: 2.0}

hydra:
  mode: MULTIRUN
  sweep:
    dir: runs/stress_training
    subdir: ${hydra:runtime.choices.variant}
  sweeper:
    params:
      +variant: glob(*)
