# @package _global_
# Perception optics cell: read noise 4 DN (every other optic at its default; camera at 60 fps, no latency).
defaults:
  - /schema/perception/default@perception
  - override /sensing: camera
  - _self_

perception:
  name: optics_read_noise_4
  about: "read noise 4 DN"
sensing:
  microscope:
    read_noise: 4.0
