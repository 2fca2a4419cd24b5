# @package _global_
# The PID baseline (model.md section 6), as in the main table.
defaults:
  - /schema/contender/default@contender
  - override /controller: pid
  - _self_

contender:
  name: pid
  about: "the PID baseline (model.md section 6), as in the main table"
  label: "PID"   # how the stress tables and figures name its method
  order: 10   # its method's place in them (and its colour)
