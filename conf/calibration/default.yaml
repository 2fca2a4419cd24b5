# What python -m micropush.calibrate may fit, within which bounds, and how hard it looks.
defaults:
  - /schema/calibration/default@_here_
  - _self_

bounds:                   # [low, high] of each fittable quantity; the nominal (simulator.*) must lie inside
  gain_factor: [0.3, 3.0]         # true / nominal rolling gain (log scale)
  tau_act: [0.005, 0.5]           # actuation lag, s (log scale)
  latency_steps: [0, 4]           # command latency, frames (enumerated)
  mobility_ratio: [0.05, 2.0]     # mu_r / mu_c (log scale)
  flow_coupling_robot: [0.0, 2.0] # c_r
  flow_coupling_cell: [0.0, 3.0]  # c_c
  mu_static: [0.0, 1.0]
  mu_kinetic: [0.0, 1.0]          # held <= mu_static
  flow_scale: [0.25, 4.0]         # the flow felt / the flow recorded (log scale)
horizon: 30               # frames per rollout: 0.5 s at 60 fps; restarted from each recorded state
stride: 30                # frames between rollout starts
samples: 4                # a rollout's prediction: the mean of this many with Brownian motion (simulator.diffusion_*,
                          # common draws for every candidate); 0: the motion without it, which biases the contact values
actuation:                # a robot-only sweep (no cell detected anywhere): the actuation alone, on the recorded clock
  latency_frames: [0, 8]  # latencies enumerated (frames of the sweep; 8 frames is 1/3 s at 24 fps)
  tau_points: 24          # lags tried: 0 and this many, log-spaced in bounds.tau_act (the best refined by a parabola)
  trim_s: 1.0             # each step's first seconds: its transient, not used for its speed
  min_step_s: 2.0         # a step: a frequency held at least this long
  stuck_factor: 3.0       # the stuck threshold: where the map's speed stays below this times the robot's no-field wander
search:
  delta: 1.0              # pseudo-Huber scale, px: a mistracked frame costs linearly beyond it
  generations: 150        # CMA-ES generations of the full search
  probe_generations: 40   # at each latency candidate
  sigma0: 0.25            # initial step, a fraction of each bound's width
  population: null        # CMA-ES population (null: 4 + 3 ln n)
  tol: 1.0e-6             # stop when the best loss improves by less than this (relative) ...
  patience: 20            # ... over this many generations
  bootstrap: 200          # resamples of the windows for the 95% intervals, each optimum moved to first order
  curvature_step: 0.1     # the finite differences of the loss's gradient and curvature, a fraction of each bound's
                          # width: closer, contact switches read as curvature and a weakly pinned value's interval shrinks
  seed: 0
