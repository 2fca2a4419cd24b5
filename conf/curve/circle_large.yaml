# A large circle (radius 120 px) for the generalisation set, counter-clockwise from (radius, 0).
defaults:
  - circle
  - _self_

radius: 120.0
