# @package _global_
# Calibration study (experiment=calibration): the MPC tuned on the calibrated plant (controller=mpc_rig) with the calibrated model, on the hidden rig
defaults:
  - /schema/recipe/default@recipe
  - /simulator/rig_calibrated@recipe.belief
  - override /simulator: rig_hidden
  - override /controller: mpc_rig
  - _self_

recipe:
  name: tuned_mpc
  about: "the MPC tuned on the calibrated plant (controller=mpc_rig) with the calibrated model, on the hidden rig"
controller:
  model:                  # what the controller believes: recipe.belief's values
    mobility_ratio: ${recipe.belief.mobility_ratio}
    flow_coupling_robot: ${recipe.belief.flow_coupling_robot}
    flow_coupling_cell: ${recipe.belief.flow_coupling_cell}

