# @package _global_
# Perception cell: the default state sensing (noisy positions at 60 Hz), the reference of the camera cells.
defaults:
  - /schema/perception/default@perception
  - _self_

perception:
  name: view_state
  about: "state sensing: true positions + 0.25 px noise at 60 Hz (the reference)"
