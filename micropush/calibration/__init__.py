"""Calibration: the plant fitted to recordings (python -m micropush.calibrate).

    replay.py  short rollouts of the physics from recorded states, for many candidate plants at once
    guess.py   closed-form first guesses (gain, latency, flow couplings) and the noise floor
    fit.py     the CMA-ES fit of the multi-step prediction error, the bootstrap, the inseparable pairs
"""
