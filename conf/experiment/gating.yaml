# @package _global_
# Where does a residual act? The MPC, the stress-trained alpha = 0.30 residual (the two shipped
# gated training seeds) and its ablation without the contact gate, at the paper's flow and at
# 1.5x, 2x and 3x its bounds, on clover and the unseen square and circle, 20 test seeds, with the
# per-step traces that analysis.gating reads (phase by phase: steps, push sides lost, |residual|).
#   python -m micropush.run experiment=gating        (48 jobs; about 6 min)
mode: eval
eval:
  trace: true
  progress: false
  resume: true            # a rerun keeps the finished jobs and completes the rest (rm -r the sweep dir to start over)

hydra:
  mode: MULTIRUN
  sweep:
    dir: runs/gating
    subdir: ${hydra:runtime.choices.contender}_${hydra:runtime.choices.stress}_${hydra:runtime.choices.curve}
  sweeper:
    params:
      +contender: mpc,stress_a030_s0,stress_a030_s2,stress_a030_nogate_s0
      stress: nominal,flow_scale_1.5,flow_scale_2,flow_scale_3
      curve: clover,square,circle
