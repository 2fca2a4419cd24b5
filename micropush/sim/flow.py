"""Background flow in the channel: a parabolic (Poiseuille) profile with a centreline speed.

Every model shares the channel geometry (axis d = (cos, sin) of `axis_deg`, centreline offset
y0 and half-width R, all in px) and differs only in how the centreline speed u_k (px/s) evolves:

- `NoFlow`: u_k = 0.
- `ConstantFlow`: u_k = speed.
- `PoiseuilleFlow`: the paper's time-varying process (model.md section 4).

The flow at a point x is u_k (1 - (s/R)^2) d, with s the signed distance of x from the
centreline across the channel; zero outside the channel.
"""

from __future__ import annotations

import math

import numpy as np

from micropush.sim.noise import NormalStream


class Flow:
    """Channel geometry and the spatial profile; subclasses evolve the centreline speed."""

    def __init__(self, half_width: float = 200.0, centreline_y: float = 0.0, axis_deg: float = 0.0):
        self.half_width = float(half_width)
        self.centreline_y = float(centreline_y)
        self.axis_deg = float(axis_deg)
        self.dx = math.cos(math.radians(axis_deg))
        self.dy = math.sin(math.radians(axis_deg))
        self.speed = 0.0  # centreline speed u_k (px/s)

    def profile(self, x: float, y: float) -> float:
        """Fraction of the centreline speed at (x, y) px: 1 - (s/R)^2 inside the channel, else 0."""
        # signed cross-channel distance from the centreline through (0, y0)
        s = -(x) * self.dy + (y - self.centreline_y) * self.dx
        q = s / self.half_width
        return 1.0 - q * q if q * q < 1.0 else 0.0

    def velocity(self, x: float, y: float) -> tuple[float, float]:
        """Flow velocity (px/s) at (x, y) px at the current step."""
        m = self.speed * self.profile(x, y)
        return m * self.dx, m * self.dy

    def reset(self, rng: np.random.Generator) -> None:
        """Start a new episode; `rng` is this flow's own stream."""

    def advance(self, dt: float) -> None:
        """Move the centreline speed from step k to k+1 (dt in s)."""


class NoFlow(Flow):
    """Still fluid: u_k = 0."""


class ConstantFlow(Flow):
    """A steady flow: u_k = `speed` (px/s) at every step."""

    def __init__(self, speed: float = 5.0, **channel):
        super().__init__(**channel)
        self.constant = float(speed)
        self.speed = self.constant

    def reset(self, rng: np.random.Generator) -> None:
        self.speed = self.constant


class PoiseuilleFlow(Flow):
    """The paper's time-varying centreline speed (model.md section 4).

    A noisy target follows a clipped random walk and the speed relaxes toward it:
        u~_{k+1} = clip(u~_k + sigma sqrt(dt) eps_k, u_min, u_max),  eps_k ~ N(0, 1)
        u_{k+1}  = clip(u_k + a (u~_{k+1} - u_k), u_min, u_max),     a = 1 - exp(-dt / tau)
    with u_0 = u~_0 ~ U[u_min, u_max].

    Args:
        u_min, u_max: bounds of the centreline speed (px/s).
        tau: relaxation time constant (s).
        sigma: noise intensity of the target (px/s per sqrt(s)).
    """

    def __init__(self, u_min: float = -10.8, u_max: float = 10.8, tau: float = 1.2, sigma: float = 2.0, **channel):
        super().__init__(**channel)
        if not u_min <= u_max:
            raise ValueError(f"flow.u_min={u_min} must be <= flow.u_max={u_max}")
        self.u_min, self.u_max = float(u_min), float(u_max)
        self.tau, self.sigma = float(tau), float(sigma)
        self.target = 0.0
        self._noise: NormalStream | None = None

    def reset(self, rng: np.random.Generator) -> None:
        self._noise = NormalStream(rng, block=1024)
        self.speed = self.target = float(rng.uniform(self.u_min, self.u_max))

    def advance(self, dt: float) -> None:
        target = self.target + self.sigma * math.sqrt(dt) * self._noise.next()
        self.target = min(max(target, self.u_min), self.u_max)
        a = 1.0 - math.exp(-dt / self.tau)
        speed = self.speed + a * (self.target - self.speed)
        self.speed = min(max(speed, self.u_min), self.u_max)
