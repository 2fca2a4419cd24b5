# @package _global_
# How many steps does a residual need? Each validation snapshot of a training (its
# train.dir/snapshots/step_<steps>.pt) on the stress study's test cells where the MPC starts to
# fail: the flow's bounds and noise x1.5 and x2, clover (the training curve) and the unseen square
# and circle, test seeds 0-19. make learning-curve passes the snapshots as controller.policy=a,b,...
# and reads them against the MPC's rows of the stress study (the same seeds and cells).
#   python -m micropush.run experiment=learning_curve controller.policy=runs/train/X/snapshots/step_0100000.pt,...
defaults:
  - override /controller: resrl
  - override /curve: clover

mode: eval
controller:
  alpha: 0.3                # the snapshots' training alpha (a policy file's sidecar refuses another)
eval:
  trace: false
  progress: false
  resume: true            # a rerun keeps the finished jobs and completes the rest (rm -r the sweep dir to start over)

hydra:
  mode: MULTIRUN
  sweep:
    dir: runs/learning_curve
    subdir: ${snapshot_label:${controller.policy}}_${hydra:runtime.choices.stress}_${hydra:runtime.choices.curve}
  sweeper:
    params:
      stress: flow_scale_1.5,flow_scale_2
      curve: clover,square,circle
