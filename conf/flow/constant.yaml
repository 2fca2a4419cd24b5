# A steady Poiseuille flow with a fixed centreline speed.
defaults:
  - /schema/flow/constant@_here_
  - /channel@_here_         # half_width, centreline_y, axis_deg, scale (conf/channel.yaml)
  - _self_

speed: 5.0                # centreline speed, px/s
