# @package _global_
# The PID with its own parameters tuned under the stress training's randomisation
# (conf/controller/pid_stress.yaml): the baseline given the residual's chance to adapt, as mpc_stress.
defaults:
  - /schema/contender/default@contender
  - override /controller: pid_stress
  - _self_

contender:
  name: pid_stress
  about: "the PID with its own parameters tuned under the stress training's randomisation (experiment=pid_tuning)"
  label: "PID tuned under stress"   # how the stress tables and figures name its method
  order: 160   # its method's place in them (and its colour)
