# @package _global_
# The nominal MPC with its parameters tuned under the stress training's randomisation
# (conf/controller/mpc_stress.yaml): the baseline given the residual's chance to adapt.
defaults:
  - /schema/contender/default@contender
  - override /controller: mpc_stress
  - _self_

contender:
  name: mpc_stress
  about: "the nominal MPC with its own parameters tuned under the stress training's randomisation (experiment=mpc_tuning)"
  label: "MPC tuned under stress"   # how the stress tables and figures name its method
  order: 40   # its method's place in them (and its colour)
