# @package controller
# The nominal MPC a residual corrects: the MPC tuned under the stress training's randomisation
# (conf/controller/mpc_stress.yaml, experiment=mpc_tuning), so that the residual starts from the
# best nominal controller there is for those conditions.
defaults:
  - /controller/mpc_stress@mpc
  - _self_

nominal: mpc_stress
