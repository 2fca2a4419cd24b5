# A steady Poiseuille flow with a fixed centreline speed.
defaults:
  - /schema/flow/constant@_here_
  - _self_

half_width: 200.0         # px
centreline_y: 0.0         # px
axis_deg: 0.0
scale: 1.0                # multiplies the speed (bounds and noise of a time-varying one); stress studies
speed: 5.0                # centreline speed, px/s
