# The flow-aware MPC (a stronger baseline than the paper's): the nominal MPC with the measured
# centreline speed in its predictions and in its push direction.
defaults:
  - mpc
  - _self_

flow_model: measured
