# Two orthogonal lemniscates joined at the origin; the paper's training curve.
defaults:
  - /schema/curve/clover@_here_
  - _self_

n_waypoints: 140          # N [paper]; 70 per lemniscate
a: 50.0                   # px
b: 50.0                   # px
