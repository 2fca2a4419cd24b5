# The hidden "rig" of the calibration study (make calibration): a plant that differs from the
# nominal one in every quantity a calibration fits, by amounts a real rig could show. The study
# only records it (the excitation protocol, python -m micropush.record) and evaluates controllers
# on it; no controller is told these values.
defaults:
  - default
  - _self_

gain_factor: 1.2          # the robot rolls 20% faster per Hz than the nominal calibration k_f says
tau_act: 0.08             # a slower field (nominal 0.05 s)
latency_steps: 1          # one frame from camera to coils (nominal 0)
mobility_ratio: 0.35      # the robot gives way more in a push (nominal 0.25)
flow_coupling_robot: 0.6  # a rougher substrate lets the flow drag the robot more (nominal 0.5)
mu_kinetic: 0.15          # (nominal 0.1)
