# @package controller
# The nominal MPC a residual corrects (controller=resrl controller/nominal=<option>): the MPC tuned
# at the paper's flow (conf/controller/mpc.yaml). Its name travels in the policy's sidecar, and a
# policy trained on another nominal MPC is refused.
defaults:
  - /controller/mpc@mpc
  - _self_

nominal: mpc
