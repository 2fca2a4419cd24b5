# @package _global_
# Perception optics cell: the cell at half contrast (body 0.06, rim 0.12) (every other optic at its default; camera at 60 fps, no latency).
defaults:
  - /schema/perception/default@perception
  - override /sensing: camera
  - _self_

perception:
  name: optics_cell_contrast_half
  about: "the cell at half contrast (body 0.06, rim 0.12)"
sensing:
  microscope:
    cell_contrast: 0.06
    ring_contrast: 0.12
  cell_depth: 0.03        # the threshold follows the contrast, as a user would set it
