# The paper's time-varying Poiseuille flow whose direction also varies: the axis angle follows
# the same bounded relaxation process as the speed, within axis_deg +- angle_range_deg.
defaults:
  - poiseuille
  - /schema/flow/poiseuille_turning@_here_
  - _self_

angle_range_deg: 45.0     # the axis stays within axis_deg +- this, deg
angle_tau: 1.2            # relaxation time constant of the angle, s (the speed's)
angle_sigma: 20.0         # noise intensity of the angle's target, deg per sqrt(s)
