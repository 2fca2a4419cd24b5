# @package _global_
# Perception optics cell: 20 ms exposure (motion blur x4) (every other optic at its default; camera at 60 fps, no latency).
defaults:
  - /schema/perception/default@perception
  - override /sensing: camera
  - _self_

perception:
  name: optics_exposure_20ms
  about: "20 ms exposure (motion blur x4)"
sensing:
  microscope:
    exposure: 0.02
