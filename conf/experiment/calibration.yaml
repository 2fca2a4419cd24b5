# @package _global_
# The sim-to-real recipe, end to end in simulation (make calibration; docs/results/calibration.md):
# a hidden "rig" (conf/simulator/rig_hidden.yaml) is recorded under the excitation protocol and
# calibrated (conf/simulator/rig_calibrated.yaml); the controllers built for the nominal plant and
# those built for the calibrated one (conf/recipe) then run on the hidden rig, with the nominal
# controllers on the nominal plant as the reference of what the mismatch costs; clover (the
# residuals' training curve) and square (unseen), the paper's flow, 20 test seeds each.
#   python -m micropush.run experiment=calibration                    (every recipe)
#   python -m micropush.run experiment=calibration +recipe=nominal_mpc   (one of them)
defaults:
  - override /flow: poiseuille

mode: eval
eval:
  episodes: 20
  trace: false
  progress: false

hydra:
  mode: MULTIRUN
  sweep:
    dir: runs/calibration
    subdir: ${recipe.name}/${hydra:runtime.choices.curve}
  sweeper:
    params:
      +recipe: glob(*)
      curve: clover,square
