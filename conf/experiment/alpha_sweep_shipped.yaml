# @package _global_
# The alpha sweep's alpha = 0.15 paper-protocol row from the shipped policy alone (no training):
# ResRL-MPC with its shipped clover policy (conf/controller/resrl.yaml) on clover under the paper's
# flow, 20 seeds; its rows join analysis/results/alpha_sweep (python -m analysis alpha_sweep_shipped run).
#   python -m micropush.run experiment=alpha_sweep_shipped        (1 job; about 2 min)
defaults:
  - override /controller: resrl
  - override /curve: clover
  - override /flow: poiseuille

mode: eval
eval:
  resume: true                # a rerun keeps the finished job (rm -r runs/alpha_sweep_shipped to start over)

hydra:
  mode: MULTIRUN
  sweep:
    dir: runs/alpha_sweep_shipped
