# A cheaper SAC protocol for the residual: the paper's (train=sac) with one gradient step every 4
# environment steps instead of 2 every step, so 125k updates against 1M over the same 500k steps.
# On a 2-core CPU an update (batch 256, [256, 256]) costs about 20 ms and an environment step
# (MPC and simulator) under 1 ms: updates are nearly all of a training's time, data is nearly free.
# Whether it reaches the paper protocol's policies is what the stress study's rows of its
# trainings answer (README, "Training").
defaults:
  - sac
  - _self_

updates_per_step: 1
update_every: 4
validation:
  every: 50000            # 10 validations: about 10% of this protocol's wall time
# its own place, so that a fast training never resumes (or overwrites) a paper-protocol one
dir: runs/train/${training_name:${curve_label:${hydra:runtime.choices.curve},${oc.select:curve.path,null}},${oc.select:controller.alpha,null},${hydra:runtime.choices.train},${train.seed}}
