# The channel every flow of conf/flow runs in, defined once (each flow file takes it in its defaults,
# `/channel@_here_`, and adds its own parameters); the nominal model believes the same geometry.
half_width: 200.0         # R, channel half-width, px (the whole workspace)
centreline_y: 0.0         # y0, px
axis_deg: 0.0             # channel axis d = +x, deg
scale: 1.0                # multiplies the speed (bounds and noise of a time-varying one); the stress studies set it
