# @package _global_
# The robustness study: PID, MPC, flow-aware MPC and ResRL-MPC (the shipped policy) on clover and
# square, 20 seeds each, at every stress level of conf/stress/ (one axis varied at a time from
# the paper's conditions; stress=nominal is the reference). The paper's step budget is kept.
#   python -m micropush.run experiment=robustness                        (168 jobs, 2 at a time)
#   python -m micropush.run experiment=robustness controller=resrl controller.policy=<policy.pt> \
#       hydra.sweep.dir=runs/robustness_<name>                            (another policy on the grid)
mode: eval
eval:
  trace: false            # episode rows only: the grid's traces would be gigabytes
  progress: false
  resume: true            # a rerun keeps the finished jobs and completes the rest (rm -r the sweep dir to start over)

hydra:
  mode: MULTIRUN
  sweep:
    dir: runs/robustness      # a fixed place for make robustness; a rerun keeps its finished jobs
    subdir: ${hydra:runtime.choices.stress}_${hydra:runtime.choices.controller}_${hydra:runtime.choices.curve}
  sweeper:
    params:
      stress: glob(*)
      controller: pid,mpc,mpc_measured,resrl
      curve: clover,square
