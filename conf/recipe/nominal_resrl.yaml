# @package _global_
# Calibration study (experiment=calibration): the shipped ResRL-MPC (alpha = 0.15), built for the nominal plant, on the hidden rig
defaults:
  - /schema/recipe/default@recipe
  - /simulator/default@recipe.belief
  - override /simulator: rig_hidden
  - override /controller: resrl
  - _self_

recipe:
  name: nominal_resrl
  about: "the shipped ResRL-MPC (alpha = 0.15), built for the nominal plant, on the hidden rig"
controller:
  model:                  # what the controller believes: recipe.belief's values
    mobility_ratio: ${recipe.belief.mobility_ratio}
    flow_coupling_robot: ${recipe.belief.flow_coupling_robot}
    flow_coupling_cell: ${recipe.belief.flow_coupling_cell}

