# @package _global_
# Perception cell: a camera in the loop at 60 fps with 3 frame(s) of latency (the default optics).
defaults:
  - /schema/perception/default@perception
  - override /sensing: camera
  - _self_

perception:
  name: view_camera_60fps_lat3
  about: "sensing=camera at 60 fps, 3 frame(s) of latency"
sensing:
  frame_rate: 60.0
  latency: 3
  predict: false   # the constant-velocity prediction the study ran with (the delay predictor: docs/model.md)
