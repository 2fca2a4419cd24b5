# @package _global_
# Perception optics cell: the cell at a quarter contrast (body 0.03, rim 0.06) (every other optic at its default; camera at 60 fps, no latency).
defaults:
  - /schema/perception/default@perception
  - override /sensing: camera
  - _self_

perception:
  name: optics_cell_contrast_quarter
  about: "the cell at a quarter contrast (body 0.03, rim 0.06)"
sensing:
  microscope:
    cell_contrast: 0.03
    ring_contrast: 0.06
  cell_depth: 0.015       # the threshold follows the contrast, as a user would set it
