# @package _global_
# Calibration study (experiment=calibration): the shipped ResRL-MPC (alpha = 0.15) on the nominal plant (the reference)
defaults:
  - /schema/recipe/default@recipe
  - /simulator/default@recipe.belief
  - override /simulator: default
  - override /controller: resrl
  - _self_

recipe:
  name: on_nominal_resrl
  about: "the shipped ResRL-MPC (alpha = 0.15) on the nominal plant (the reference)"
controller:
  model:                  # what the controller believes: recipe.belief's values
    mobility_ratio: ${recipe.belief.mobility_ratio}
    flow_coupling_robot: ${recipe.belief.flow_coupling_robot}
    flow_coupling_cell: ${recipe.belief.flow_coupling_cell}

