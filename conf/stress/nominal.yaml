# @package _global_
# The paper's conditions: no stress (the reference row of every axis).

stress:
  axis: nominal
  level: 1.0
