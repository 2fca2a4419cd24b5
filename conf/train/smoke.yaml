# A tiny run that exercises every part of training (tests, quick checks); it learns nothing.
defaults:
  - sac
  - _self_

total_steps: 300
learning_starts: 100
batch_size: 32
buffer_size: 1000
hidden: [32, 32]
validation:
  every: 100
  episodes: 2
  n_resamples: 100
  cells:
    - {curve: clover, flow_scale: 1.0}
checkpoint_every: 100
