# The excitation protocol (micropush/control/excitation.py): what to run on a rig, or on a plant,
# to record data a calibration can identify (python -m micropush.calibrate). It serves no task:
#   python -m micropush.run controller=excitation task.max_cte=1e9 task.max_steps=3600 eval.trace=true
#   python -m micropush.record <run dir>
defaults:
  - /schema/controller/excitation@_here_
  - _self_

_target_: micropush.control.excitation.ExcitationController
hold_s: 0.1               # each switching command is held this long: ~6 frames at 60 fps, so latency shows, s
switch_s: 1.0             # switching segment, s
free_s: 0.5               # no field: the flow alone moves robot and cell, s
push_s: 1.5               # a push at the cell, aimed off its centre, s
speed_min: 0.2            # switching speeds, fractions of v_max
speed_max: 1.0
spread_deg: 90.0          # switching headings about the direction to the point behind the cell, deg
push_speed: 0.6           # push speed, fraction of v_max
offset: 0.5               # the push aims up to this fraction of the contact distance off the cell centre
react_s: 0.5              # reads the tracked positions this often and steers by them until the next read: a
                          # calibration window (calibration.stride frames, 0.5 s at 60 fps) then replays commands
                          # that did not answer its own Brownian motion, which would read as friction, s
