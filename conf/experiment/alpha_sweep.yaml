# @package _global_
# The paper's residual-bound sweep (Sec. V-B): train ResRL-MPC on clover for each alpha with the
# paper's protocol, then evaluate each trained policy on eval.episodes (20) seeds.
#   python -m micropush.run experiment=alpha_sweep            (3 jobs, 2 at a time locally)
#   python -m micropush.run experiment=alpha_sweep train.seed=0,1,2   (more training seeds)
defaults:
  - override /controller: resrl
  - override /curve: clover
  - override /flow: poiseuille

mode: train
train:
  final_eval: true        # after training, evaluate the policy on eval.episodes seeds
  resume: true            # a rerun continues each training from its checkpoint (or starts it)

hydra:
  mode: MULTIRUN
  sweep:
    dir: runs/alpha_sweep      # a fixed place for make tables / make figures; a rerun replaces its jobs
    subdir: ${training_name:${hydra:runtime.choices.curve},${controller.alpha},${hydra:runtime.choices.train},${train.seed}}   # the run's one name (its train.dir's, its policy's)
  sweeper:
    params:
      controller.alpha: 0.05,0.15,0.30
      train.seed: 0
