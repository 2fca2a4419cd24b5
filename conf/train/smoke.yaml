# A tiny run that exercises every part of training (tests, quick checks); it learns nothing.
defaults:
  - sac
  - _self_

total_steps: 300
learning_starts: 100
batch_size: 32
buffer_size: 1000
hidden: [32, 32]
eval_every: 100
eval_episodes: 1
checkpoint_every: 100
