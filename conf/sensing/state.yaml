# What a controller sees by default (model.md section 5): the true positions plus Gaussian noise of
# simulator.position_noise px at every control step, velocities through the exponential filter of
# simulator.velocity_filter_tau s. The simulator holds both values (they are part of its model).
defaults:
  - /schema/sensing/state@_here_
  - _self_

_target_: null
predict: false          # true: the seen state carried over simulator.latency_steps (the commands in flight; model.md 5b)
predict_drift: none     # measured: the predictor adds the flow's drift on the robot from the measured centreline speed
observe_drift: false    # true: the drift observer's centreline-speed estimate in the observation (flow_estimate; model.md 5c)
observer_tau: 0.5       # s, the observer's time constant
