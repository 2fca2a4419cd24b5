# The cheapest SAC protocol the learning curve supports: train=fast (one update every 4 environment
# steps) stopped at 2e5 steps, 48,751 updates. The learning-curve study (tables/learning_curve.md)
# puts the stress-trained residual's gain inside its final (500k-step) interval from the 200k-step
# snapshot on (+0.16 [+0.08, +0.23] against +0.19 [+0.12, +0.28]), and not at 100k (+0.09); a
# 60k-step probe did not reach it either. About 0.08 of the paper protocol's time (make bench).
defaults:
  - fast
  - _self_

total_steps: 200000
validation:
  every: 50000            # 4 validations, each kept in snapshots/: the learning curve's 50k-200k
# its own place, so that a lean training never resumes (or overwrites) a fast or paper-protocol one
dir: runs/train/${training_name:${curve_label:${hydra:runtime.choices.curve},${oc.select:curve.path,null}},${oc.select:controller.alpha,null},${hydra:runtime.choices.train},${train.seed}}
