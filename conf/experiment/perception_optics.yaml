# @package _global_
# How well does the tracker see? The PID on clover under the paper's flow with a camera at 60 fps,
# one optic varied at a time from the defaults (conf/perception/optics_*: blur, read and shot
# noise, the cell's contrast, motion blur), 5 test seeds each; the rows carry each episode's
# tracking error (seen against true, px) and miss rate per object.
#   python -m micropush.run experiment=perception_optics   (9 jobs, a few minutes)
defaults:
  - override /curve: clover
  - override /controller: pid

mode: eval
eval:
  episodes: 5
  trace: false
  progress: false

hydra:
  mode: MULTIRUN
  sweep:
    dir: runs/perception_optics
    subdir: ${hydra:runtime.choices.perception}
  sweeper:
    params:
      +perception: glob(optics_*)
