# @package _global_
# Perception cell: a camera in the loop at 24 fps with 2 frame(s) of latency (the default optics).
defaults:
  - /schema/perception/default@perception
  - override /sensing: camera
  - _self_

perception:
  name: view_camera_24fps_lat2
  about: "sensing=camera at 24 fps, 2 frame(s) of latency"
sensing:
  frame_rate: 24.0
  latency: 2
  predict: false   # the constant-velocity prediction the study ran with (the delay predictor: docs/model.md)
