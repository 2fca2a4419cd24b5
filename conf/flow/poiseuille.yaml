# The paper's time-varying Poiseuille flow (model.md section 4) [paper].
defaults:
  - /schema/flow/poiseuille@_here_
  - /channel@_here_         # half_width, centreline_y, axis_deg, scale (conf/channel.yaml)
  - _self_

u_min: -10.8              # centreline speed bounds, px/s [paper]
u_max: 10.8
tau: 1.2                  # relaxation time constant, s [paper]
sigma: 2.0                # target noise intensity [paper]
