# Task rules [paper] and reset ranges (ours). Evaluation resets are deterministic.
defaults:
  - /schema/task/default@_here_
  - _self_

reach_radius: 2.0         # r_wp, px [paper]
max_cte: 10.0             # e_max, failure when |e| exceeds it, px [paper]
max_steps: 3000           # K_max, truncation [paper]
spawn_gap: 2.0            # robot-cell surface gap at reset, px
randomize: false          # true for training resets (random start, centre, scale, pose)
centre_jitter: 20.0       # +- px per axis (training)
scale_range: [0.9, 1.1]   # curve scale factor (training)
pose_jitter: 1.0          # +- px per axis on the robot spawn point (training)
angle_jitter_deg: 10.0    # +- deg on the spawn direction (training)
judge: truth              # progress and failure judged on the true cell position; seen: on the seen one, as a
                          # rig (python -m micropush.serve) must
plant_ranges: null        # {flow_scale, latency_steps, gain_factor: [low, high]} drawn at every reset (mode=train uses train.randomize)
