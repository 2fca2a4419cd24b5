# Still fluid: u = 0 everywhere.
defaults:
  - /schema/flow/none@_here_
  - _self_

half_width: 200.0         # px
centreline_y: 0.0         # px
axis_deg: 0.0
scale: 1.0                # multiplies the speed (bounds and noise of a time-varying one); stress studies
