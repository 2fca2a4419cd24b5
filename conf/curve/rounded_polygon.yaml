# A regular polygon with rounded corners, counter-clockwise; equally spaced by arc length.
defaults:
  - /schema/curve/rounded_polygon@_here_
  - _self_

n_waypoints: 140          # N
sides: 3
radius: 90.0              # circumradius of the sharp polygon, px
corner_radius: 20.0       # px
