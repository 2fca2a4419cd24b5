# @package _global_
# What does a camera cost each controller? The PID, the MPC, the stress-tuned MPC, the shipped
# residual and a stress-trained residual (conf/contender) on clover, with state sensing and with a
# camera in the loop at 60 and 24 fps and 0-3 frames of latency (conf/perception/view_*), at the
# paper's flow and at 1.5x, 20 test seeds each (paired across cells by seed).
#   python -m micropush.run experiment=perception          (90 jobs, 2 at a time; about an hour on 2 cores)
defaults:
  - override /curve: clover

mode: eval
eval:
  episodes: 20
  trace: false
  progress: false

hydra:
  mode: MULTIRUN
  sweep:
    dir: runs/perception
    subdir: ${hydra:runtime.choices.contender}/${hydra:runtime.choices.perception}/${hydra:runtime.choices.stress}
  sweeper:
    params:
      +contender: pid,mpc,mpc_stress,resrl_nominal,stress_a030_s0
      +perception: glob(view_*)
      stress: nominal,flow_scale_1.5
