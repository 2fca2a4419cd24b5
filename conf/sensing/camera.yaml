# A camera in the loop: every control step is one brightfield microscope frame, rendered, then the
# robot and the cell located in crops (OpenCV threshold and moments, as the rig does; circle fits
# through the outlines in contact) and a constant-velocity Kalman filter per object (bridges missed
# frames, predicts across the camera's latency). Below the control rate the controller runs at the
# frame rate (the plant's step becomes the frame interval). Units: px, s, Hz.
defaults:
  - /schema/sensing/camera@_here_
  - _self_

_target_: micropush.sensing.camera.CameraSensing
frame_rate: 60.0        # Hz; the rig's camera runs at 24 (sensing.frame_rate=24); at most 1/simulator.dt
latency: 0              # frames between exposure and the controller's view
drop: 0.0               # probability that a frame is lost
locator: opencv         # opencv (0.1 ms a crop) or trackpy (trackpy.locate, a few ms; docs/results/perception.md)
crop: 48                # px, the side of the crop searched around each prediction
robot_depth: 0.35       # the robot: pixels darker than 1 - 0.35 of the local background
cell_depth: 0.06        # the cell: pixels darker than 1 - 0.06 of it (its body and rim)
search_after: 3         # missed frames before the whole frame is searched
accel_sigma: 600.0      # px/s^2, the Kalman filter's white acceleration
meas_sigma: 0.15        # px, its measurement noise
predict: true           # delay compensation: the estimate at capture carried over latency + simulator.latency_steps
                        # through the commands in flight (model.md 5b); false: constant velocity over latency only
predict_drift: none     # measured: the predictor adds the flow's drift on the robot from the measured centreline speed
observe_drift: false    # true: the drift observer's centreline-speed estimate in the observation (flow_estimate; model.md 5c)
observer_tau: 0.5       # s, the observer's time constant
save_frames: false      # write every frame it rendered as PNGs: <run dir>/frames/seed_<seed>/frame_<k>.png
microscope:
  _target_: micropush.sensing.render.Microscope
  width: 640            # px, field of view
  height: 480           # px
  px_size: 0.345        # um per image px: the rig's (3.45 um pixels, 10x); the simulator's px is 0.345 um
  bit_depth: 8          # 8 or 12
  background: 0.75      # background level, fraction of full scale
  vignetting: 0.15      # relative fall-off to the corners
  drift: 0.03           # relative amplitude of the slow illumination drift
  drift_period: 20.0    # s
  psf_sigma: 1.2        # px, Gaussian point-spread function
  exposure: 0.005       # s, the rig's 5 ms (motion blur over it)
  robot_contrast: 0.7   # the robot's absorbance (a dark sphere)
  cell_contrast: 0.12   # the cell's faint body
  ring_contrast: 0.25   # its dark rim
  ring_width: 0.8       # px, the rim's sigma
  full_well: 10000.0    # electrons at full scale (shot noise)
  read_noise: 1.0       # DN
  blur_samples: 3       # positions averaged over the exposure
