# Still fluid: u = 0 everywhere.
defaults:
  - /schema/flow/none@_here_
  - /channel@_here_         # half_width, centreline_y, axis_deg, scale (conf/channel.yaml)
  - _self_

