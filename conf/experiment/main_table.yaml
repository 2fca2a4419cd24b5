# @package _global_
# The main comparison (Sec. VI-A): PID, MPC and ResRL-MPC (alpha = 0.15, the shipped policy) on
# circle, clover and square under the paper's flow, 20 seeds each, plus the flow-aware MPC.
#   python -m micropush.run experiment=main_table
defaults:
  - override /flow: poiseuille

mode: eval
eval:
  resume: true                # a rerun keeps the finished jobs and completes the rest (rm -r runs/main_table to start over)

hydra:
  mode: MULTIRUN
  sweep:
    dir: runs/main_table      # a fixed place for make tables / make figures
  sweeper:
    params:
      controller: pid,mpc,mpc_measured,resrl
      curve: circle,clover,square
