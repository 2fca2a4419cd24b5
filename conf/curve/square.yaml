# Square, counter-clockwise from the corner (side/2, -side/2); 35 waypoints per side.
defaults:
  - /schema/curve/square@_here_
  - _self_

n_waypoints: 140          # N [paper]
side: 150.0               # px
