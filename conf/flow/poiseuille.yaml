# The paper's time-varying Poiseuille flow (model.md section 4) [paper].
defaults:
  - /schema/flow/poiseuille@_here_
  - _self_

half_width: 200.0         # R, channel half-width, px (the whole workspace)
centreline_y: 0.0         # y0, px
axis_deg: 0.0             # channel axis d = +x
scale: 1.0                # multiplies the speed (bounds and noise of a time-varying one); the stress studies set it
u_min: -10.8              # centreline speed bounds, px/s [paper]
u_max: 10.8
tau: 1.2                  # relaxation time constant, s [paper]
sigma: 2.0                # target noise intensity [paper]
