"""What a controller sees: noisy state (`state`), or rendered microscope frames through a tracker
(`camera`), then the velocity estimator; shared by the simulator, the rig emulator and a rig."""
