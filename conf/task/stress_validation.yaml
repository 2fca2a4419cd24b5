# The stress training's episodes for evaluation: the training resets (random start, centre, scale,
# pose) and its plant draws at every episode, as experiment=stress_training's train.randomize. For
# validation seeds (1000 and up; never the test seeds 0-19): experiment=mpc_tuning, mpc_reference.
defaults:
  - default
  - _self_

randomize: true             # the training resets ...
plant_ranges:               # ... and the stress training's plant draws
  flow_scale: [1.0, 2.5]
  latency_steps: [0, 0]
  gain_factor: [1.0, 1.0]
