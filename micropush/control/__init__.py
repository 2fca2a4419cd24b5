"""Controllers behind one interface: `reset(rng)`, then `act(obs) -> u` (px/s) each step.

PID and MPC are plain numpy / cvxpy; the residual policy's forward pass is the only torch here.
"""
