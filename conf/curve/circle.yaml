# Circle, counter-clockwise from (radius, 0).
defaults:
  - /schema/curve/circle@_here_
  - _self_

n_waypoints: 140          # N [paper]
radius: 90.0              # px
