# @package _global_
# Perception optics cell: full well 2500 e- (shot noise x2) (every other optic at its default; camera at 60 fps, no latency).
defaults:
  - /schema/perception/default@perception
  - override /sensing: camera
  - _self_

perception:
  name: optics_full_well_2500
  about: "full well 2500 e- (shot noise x2)"
sensing:
  microscope:
    full_well: 2500.0
