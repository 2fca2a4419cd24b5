# PID pushing controller (model.md section 7). Tuned on flow=none and the paper's flow, see
# analysis/tune_pid.py and the README; the values below are the chosen ones.
defaults:
  - /schema/controller/pid@_here_
  - _self_

_target_: micropush.control.pid.PIDController
robot_radius: ${simulator.robot_radius}   # px, the controller knows the nominal geometry
cell_radius: ${simulator.cell_radius}     # px
v_max: ${simulator.v_max}                 # px/s
dt: ${simulator.dt}                       # s
v_push: 50.0              # feed-forward push speed when aligned, px/s
kp: 8.0                   # push-point error gain, 1/s
ki: 2.0                   # integral gain, 1/s^2 (rejects the flow's slow pull on the robot)
kd: 0.2                   # gain on the robot-cell relative velocity
integral_limit: 2.0       # anti-windup clamp, px s
gate_deg: 15.0            # push feed-forward full below gate/2, zero at the gate, deg
orbit_angle_deg: 60.0     # misalignment beyond which the robot goes round the cell, deg
clearance: 4.0            # surface gap of the way round, px
orbit_gain: 10.0          # gain toward the next point on the way round, 1/s
orbit_step_deg: 40.0      # arc look-ahead on the way round, deg
slow_radius: 0.0          # slow the push inside this distance to the goal, px (0: off)
