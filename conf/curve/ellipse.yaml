# An ellipse, counter-clockwise from (a, 0); waypoints equally spaced by arc length.
defaults:
  - /schema/curve/ellipse@_here_
  - _self_

n_waypoints: 140          # N
a: 100.0                  # semi-axis along x, px
b: 50.0                   # semi-axis along y, px (aspect 2)
