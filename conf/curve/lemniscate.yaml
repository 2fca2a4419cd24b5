# A figure-eight (lemniscate of Gerono) through the origin; equally spaced by arc length.
defaults:
  - /schema/curve/lemniscate@_here_
  - _self_

n_waypoints: 140          # N
a: 90.0                   # half-width, px
