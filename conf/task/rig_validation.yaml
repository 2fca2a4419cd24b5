# The rig's conditions for tuning (experiment=rig_pid_tuning, rig_mpc_tuning): the stress
# validation's episodes (the training resets and flow scale ~ U[1, 2.5] per episode) with the
# command latency drawn from 0-3 frames per episode. Run at the camera's 24 fps, a frame is a
# control step, so this is 0-125 ms of delay; the delay predictor (sensing.predict) is told the
# episode's latency, as a rig's is calibrated (docs/rig.md).
defaults:
  - stress_validation
  - _self_

plant_ranges:
  flow_scale: [1.0, 2.5]
  latency_steps: [0, 3]
  gain_factor: [1.0, 1.0]
