# Your own curve: columns x, y (CSV with or without a header, or an (N, 2) .npy), resampled by arc length.
#   python -m micropush.run curve=file curve.path=my_curve.csv [curve.units=um] [curve.centre=true curve.fit=80]
defaults:
  - /schema/curve/file@_here_
  - _self_

n_waypoints: 140          # N
path: ???                 # the file (required)
units: px                 # px, or um (0.345 um per px)
closed: true              # the curve returns to its first point; false: it ends at its last (success there)
centre: false             # move the bounding-box centre to the origin
fit: null                 # scale so that the larger bounding-box half-size is this many px
