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
