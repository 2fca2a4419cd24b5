# @package _global_
# The PID baseline (model.md section 6), as in the main table.
defaults:
  - override /controller: pid
