# lab_sweep: the actuation fitted by python -m micropush.calibrate to a robot-only sweep
# (runs/actuation_sweep/sweep.parquet: 11867 frames at 23.4 fps; report: runs/actuation_sweep/fit).
# latency_steps counts frames of the sweep: use it at its frame rate. The rest is the nominal plant.
defaults:
  - default
  - _self_

latency_steps: 4  # 95% [4, 4]
tau_act: 0.005822  # 95% [0.005, 0.007907]
k_f: 8.696713  # the proportional fit, px/s per Hz (95% [8.33, 8.982]); the map below replaces it
gain_factor: 1.0
# no stuck threshold: at every swept frequency the robot rolls faster than it wanders with no field
speed_map:
  freq_hz: [0.0, 0.1, 1.123077, 2.146154, 3.169231, 4.192308, 5.215385, 6.238462, 7.261538, 8.284615, 9.307692, 10.330769, 11.353846, 12.376923, 13.4, 14.423077, 15.446154, 16.469231, 17.492308, 18.515385, 19.538462, 20.561538, 21.584615, 22.607692, 23.630769, 24.653846, 25.676923, 26.7, 27.723077, 28.746154, 29.769231, 30.792308, 31.815385, 32.838462, 33.861538, 34.884615, 35.907692, 36.930769, 37.953846, 38.976923, 40.0]
  speed_px_s: [0.0, 1.873623, 8.636773, 17.850891, 30.308038, 47.405026, 56.131548, 58.777283, 88.311984, 93.028276, 93.028276, 93.028276, 93.028276, 93.028276, 101.905903, 124.396104, 138.735551, 143.907709, 158.33636, 166.489202, 166.489202, 166.489202, 180.428607, 180.428607, 189.85354, 190.97119, 215.813272, 215.813272, 217.636405, 219.3994, 279.933075, 279.933075, 308.258209, 308.258209, 310.461088, 310.461088, 310.461088, 325.912287, 325.912287, 343.602008, 343.602008]
