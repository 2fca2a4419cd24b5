# Evaluation: episodes with seeds seed, seed+1, ...; deterministic resets.
defaults:
  - /schema/eval/default@_here_
  - _self_

episodes: 20              # the paper's n = 20
seed: 0                   # first episode seed
workers: 1                # parallel processes for the episodes (results identical to serial)
trace: true               # write the per-step trace file
progress: true            # show a progress bar (where stderr is a terminal: none in log files)
resume: false             # true: continue the run in this directory (hydra.run.dir), running only its missing seeds; a complete run of the same config is kept
