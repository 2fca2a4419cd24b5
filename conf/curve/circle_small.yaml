# A small circle (radius 60 px) for the generalisation set, counter-clockwise from (radius, 0).
defaults:
  - circle
  - _self_

radius: 60.0
