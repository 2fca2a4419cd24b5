import numpy as np
import pytest

from micropush.sim.flow import NoFlow
from micropush.sim.simulator import Simulator


@pytest.fixture
def quiet_sim():
    """A simulator with no flow, no Brownian motion and no sensing noise."""
    return Simulator(flow=NoFlow(), diffusion_robot=0.0, diffusion_cell=0.0, position_noise=0.0)


def place(sim, robot, cell, seed=0):
    return sim.reset(np.asarray(robot, float), np.asarray(cell, float), np.random.default_rng(seed))


def ctrl_c_delivered() -> None:
    """A child's preexec_fn: SIGINT at its default, as at a terminal. A suite started in the
    background of a non-interactive shell (`make test &`) inherits SIGINT ignored, and a Python
    started with SIGINT ignored keeps ignoring it: a Ctrl-C test would then test nothing."""
    import signal

    signal.signal(signal.SIGINT, signal.SIG_DFL)
