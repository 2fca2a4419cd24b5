# @package _global_
# What the tuning changes: the MPC with its paper-flow parameters (conf/controller/mpc.yaml) and with
# the shipped stress tuning (conf/controller/mpc_stress.yaml) on experiment=mpc_tuning's 50
# validation episodes (clover, seeds 1000-1049, the stress training's resets and flow draws). The
# tuned one repeats the best trial's episodes; tables/mpc_tuning.md lists both below the trials.
# The same for the PID (conf/controller/pid.yaml, pid_stress.yaml; tables/pid_tuning.md).
#   python -m micropush.run experiment=mpc_reference          (4 jobs, under a minute each)
defaults:
  - override /curve: clover
  - override /task: stress_validation

mode: eval
eval:
  episodes: 50
  seed: 1000
  trace: false
  progress: false

hydra:
  mode: MULTIRUN
  sweep:
    dir: runs/mpc_reference
    subdir: ${hydra:runtime.choices.controller}
  sweeper:
    params:
      controller: mpc,mpc_stress,pid,pid_stress   # controller=pid,pid_stress reruns those alone (the others' rows are kept)
