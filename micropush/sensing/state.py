"""State sensing (model.md section 5, the default `sensing=state`): the true positions plus
Gaussian noise of sigma_p px at every control step, then the velocity filter."""

from __future__ import annotations

import numpy as np

from micropush.seeding import NormalStream
from micropush.sensing.estimator import VelocityFilter


class Seen:
    """One step's measurement: positions (px), estimated velocities (px/s), detection flags.
    Plain attributes, no copies: it is made at every control step."""

    __slots__ = ("p_r", "p_c", "v_r", "v_c", "robot_ok", "cell_ok")

    def __init__(self, p_r, p_c, v_r, v_c, robot_ok=True, cell_ok=True):
        self.p_r, self.p_c, self.v_r, self.v_c = p_r, p_c, v_r, v_c
        self.robot_ok, self.cell_ok = robot_ok, cell_ok


class StateSensing:
    """Noisy true positions, filtered velocities.

    Args:
        position_noise: sigma_p of each seen coordinate (px).
        velocity_filter_tau: the velocity filter's time constant (s).
    """

    capture_lag = 0  # frames between what it reports and now: none, it sees the present

    def __init__(self, position_noise: float, velocity_filter_tau: float):
        self.sigma_p, self.tau = float(position_noise), float(velocity_filter_tau)
        self.filter: VelocityFilter | None = None
        self._noise: NormalStream | None = None

    def reset(self, rng: np.random.Generator, plant) -> None:
        """Start the episode's noise stream from `rng`; `plant` gives dt and the radii."""
        self._noise = NormalStream(rng)
        self.filter = VelocityFilter(self.tau, plant.dt)

    def episode_stats(self) -> dict:
        """No columns: the noise is simulator.position_noise, the same in every episode."""
        return {}

    def measure(self, rx: float, ry: float, cx: float, cy: float, first: bool = False) -> Seen:
        """This step's view of true positions (px); `first` starts the filter afresh."""
        s, noise = self.sigma_p, self._noise
        p = [rx + s * noise.next(), ry + s * noise.next(), cx + s * noise.next(), cy + s * noise.next()]
        if first:
            self.filter.reset(p)
            v = self.filter.v
        else:
            v = self.filter.update(p)
        return Seen((p[0], p[1]), (p[2], p[3]), [v[0], v[1]], [v[2], v[3]])
