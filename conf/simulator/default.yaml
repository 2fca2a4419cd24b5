# The physics of model.md sections 1-5. Units: px (1 px = 0.345 um), s, px/s.
defaults:
  - /schema/simulator/default@_here_
  - _self_

dt: 0.016666666666666666  # control and physics step, 1/60 s [paper]
n_sub: 4                  # physics substeps per control step
half_extent: 200.0        # workspace is [-200, 200]^2 px
robot_radius: 7.0         # a_r, px (a 5 um rolling sphere)
cell_radius: 10.0         # a_c, px (a 7 um cell)
v_max: 50.0               # shared speed envelope, px/s [paper]
envelope_eps: 1.0e-6      # px/s [paper]
k_f: 3.85                 # field calibration, px/s per Hz (v_max is 13 Hz)
gain_factor: 1.0          # true / nominal rolling gain (model mismatch knob)
tau_act: 0.05             # first-order actuation lag, s
mobility_ratio: 0.25      # mu_r / mu_c: w_r = 0.2, w_c = 0.8 (head-on push moves the cell at 0.8 v)
flow_coupling_robot: 0.5  # c_r, near-wall rolling robot
flow_coupling_cell: 1.0   # c_c
diffusion_robot: 0.35     # D_r, px^2/s
diffusion_cell: 0.5       # D_c, px^2/s
near_field_gap: 3.0       # h_nf, lubrication acts below this gap, px
lubrication_length: 1.0   # l in phi(h) = h / (h + l), px
touch_gap: 0.1            # h_touch, surface roughness: contact and friction below this gap, px
mu_static: 0.2            # stick while |v_t| <= mu_s v_n
mu_kinetic: 0.1           # slip reduces |v_t| by mu_k v_n
contact_gap: 1.5          # h_ct of the proximity contact indicator I_ct, px
position_noise: 0.25      # sigma_p of sensed positions, px
velocity_filter_tau: 0.1  # exponential filter of finite-difference velocities, s
latency_steps: 0          # d: the command applied at step k is the one computed at k - d (zeros first)
speed_map: null           # {freq_hz: [...], speed_px_s: [...]}: a calibrated monotone table in place of k_f
                          # (python -m micropush.calibrate on a robot-only sweep writes it)
