# @package _global_
# Calibration study (experiment=calibration): ResRL-MPC (alpha = 0.30) trained on the calibrated plant (train=lean, seed 2) on the MPC with the calibrated model, on the hidden rig
defaults:
  - /schema/recipe/default@recipe
  - /simulator/rig_calibrated@recipe.belief
  - override /simulator: rig_hidden
  - override /controller: resrl
  - _self_

recipe:
  name: residual_s2
  about: "ResRL-MPC (alpha = 0.30) trained on the calibrated plant (train=lean, seed 2) on the MPC with the calibrated model, on the hidden rig"
controller:
  model:                  # what the controller believes: recipe.belief's values
    mobility_ratio: ${recipe.belief.mobility_ratio}
    flow_coupling_robot: ${recipe.belief.flow_coupling_robot}
    flow_coupling_cell: ${recipe.belief.flow_coupling_cell}
  policy: rig_residual_s2   # micropush/policies/rig_residual_s2 (experiment=calibration_training)
  alpha: 0.3
