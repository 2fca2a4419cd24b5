# @package _global_
# Does the residual help where the MPC breaks? Every contender of conf/contender/ (PID, MPC,
# flow-aware MPC, the shipped nominally trained ResRL-MPC and each stress-trained policy of
# experiment=stress_training) on the robustness study's flow axis (the paper's flow and its bounds
# x1.25-3), on clover (the training curve) and square, circle (unseen), 20 test seeds each.
#   python -m micropush.run experiment=stress_eval        (15 jobs a contender, 2 at a time; docs/costs.md)
# A contender whose policy.pt does not exist yet fails in one line; the other jobs' rows are kept.
mode: eval
eval:
  trace: false
  progress: false
  resume: true            # a rerun keeps the finished jobs and completes the rest (rm -r the sweep dir to start over)

hydra:
  mode: MULTIRUN
  sweep:
    dir: runs/stress_eval
    subdir: ${hydra:runtime.choices.contender}_${hydra:runtime.choices.stress}_${hydra:runtime.choices.curve}
  sweeper:
    params:
      +contender: glob(*)
      stress: nominal,flow_scale_1.25,flow_scale_1.5,flow_scale_2,flow_scale_3
      curve: clover,square,circle
