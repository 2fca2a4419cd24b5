# @package _global_
# The held-out generalisation set: PID, MPC, flow-aware MPC and ResRL-MPC (the shipped policy,
# trained on clover) on six curves none of them was tuned or trained on, 20 seeds each, the
# paper's flow. (The baselines were tuned on circle, clover and square.)
#   python -m micropush.run experiment=generalisation
#   python -m micropush.run experiment=generalisation controller=resrl controller.policy=<policy.pt> \
#       hydra.sweep.dir=runs/generalisation_<name>        (another policy on the same curves)
mode: eval
eval:
  progress: false
  resume: true            # a rerun keeps the finished jobs and completes the rest (rm -r the sweep dir to start over)

hydra:
  mode: MULTIRUN
  sweep:
    dir: runs/generalisation
  sweeper:
    params:
      controller: pid,mpc,mpc_measured,resrl
      curve: ellipse,lemniscate,rose,rounded_polygon,circle_small,circle_large
