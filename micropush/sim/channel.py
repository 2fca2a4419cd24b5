"""The channel's geometry and its parabolic (Poiseuille) profile: the one place the formula lives.

Both the true flow (`micropush.sim.flow`) and a controller's nominal flow model
(`micropush.control.model`) use it, and the figures draw it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field


@dataclass(frozen=True)
class Channel:
    """A straight channel of half-width R (px) whose centreline passes through (0, y0) along the
    axis d = (cos, sin) of `axis_deg`."""

    half_width: float
    centreline_y: float
    axis_deg: float
    dx: float = field(init=False, repr=False)
    dy: float = field(init=False, repr=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "half_width", float(self.half_width))
        object.__setattr__(self, "centreline_y", float(self.centreline_y))
        object.__setattr__(self, "axis_deg", float(self.axis_deg))
        object.__setattr__(self, "dx", math.cos(math.radians(self.axis_deg)))
        object.__setattr__(self, "dy", math.sin(math.radians(self.axis_deg)))

    def profile(self, x: float, y: float) -> float:
        """Fraction of the centreline speed at (x, y) px: 1 - (s/R)^2 inside the channel, else 0,
        with s the signed cross-channel distance from the centreline."""
        return profile_at(x, y, self.dx, self.dy, self.centreline_y, self.half_width)


def profile_at(x: float, y: float, dx: float, dy: float, centreline_y: float, half_width: float) -> float:
    """The profile at (x, y) px of a channel of axis (dx, dy) through (0, centreline_y), half-width px."""
    return poiseuille_profile((-(x) * dy + (y - centreline_y) * dx) / half_width)


def profile_array(x, y, dx: float, dy: float, centreline_y: float, half_width: float):
    """`profile_at` on numpy arrays of positions (px): the calibration's rollouts of many plants."""
    import numpy as np

    q = (-x * dy + (y - centreline_y) * dx) / half_width
    return np.where(q * q < 1.0, 1.0 - q * q, 0.0)


def poiseuille_profile(q: float) -> float:
    """1 - q^2 for |q| < 1, else 0, where q = s / R is the normalised cross-channel offset."""
    return 1.0 - q * q if q * q < 1.0 else 0.0
