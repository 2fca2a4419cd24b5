# No experiment tracking: the result files (episodes.csv, eval.csv) only.
defaults:
  - /schema/logger/none@_here_
  - _self_

_target_: null
