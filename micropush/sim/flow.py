"""Background flow in the channel: a parabolic (Poiseuille) profile with a centreline speed.

Every model shares the channel geometry (`micropush.sim.channel.Channel`: axis d of `axis_deg`,
centreline offset y0 and half-width R, all in px) and differs only in how the centreline speed
u_k (px/s) evolves:

- `NoFlow`: u_k = 0.
- `ConstantFlow`: u_k = speed.
- `PoiseuilleFlow`: the paper's time-varying process (model.md section 4).
- `TurningPoiseuilleFlow`: the same process, plus the axis angle following a process of the same
  kind (a flow whose direction varies in time).

The flow at a point x is u_k (1 - (s/R)^2) d, with s the signed distance of x from the
centreline across the channel; zero outside the channel.

`scale` (>= 0) multiplies the speed process's bounds and noise: the process runs at scale 1 and
its output is multiplied by `scale`, so that seed s's flow at scale k is exactly k times its flow
at scale 1 (the stress levels of a robustness study are paired across seeds).
"""

from __future__ import annotations

import math

import numpy as np

from micropush.seeding import NormalStream
from micropush.sim.channel import Channel, profile_at


class Flow:
    """Channel geometry and the spatial profile; subclasses evolve the centreline speed."""

    def __init__(self, *, half_width: float, centreline_y: float, axis_deg: float,
                 scale: float):
        if not scale >= 0:
            raise ValueError(f"flow.scale={scale} is not allowed: must be >= 0")
        self.channel = Channel(half_width, centreline_y, axis_deg)
        self.half_width = self.channel.half_width
        self.centreline_y = self.channel.centreline_y
        self.axis_deg = self.channel.axis_deg
        self.dx, self.dy = self.channel.dx, self.channel.dy  # the current axis (a turning flow moves it)
        self.scale = float(scale)
        self.speed = 0.0  # centreline speed u_k (px/s)

    def profile(self, x: float, y: float) -> float:
        """Fraction of the centreline speed at (x, y) px about the current axis."""
        return profile_at(x, y, self.dx, self.dy, self.centreline_y, self.half_width)

    def velocity(self, x: float, y: float) -> tuple[float, float]:
        """Flow velocity (px/s) at (x, y) px at the current step."""
        m = self.speed * self.profile(x, y)
        return m * self.dx, m * self.dy

    @property
    def angle_deg(self) -> float:
        """The current axis angle (deg)."""
        return self.axis_deg

    def reset(self, rng: np.random.Generator) -> None:
        """Start a new episode; `rng` is this flow's own stream."""

    def advance(self, dt: float) -> None:
        """Move the centreline speed from step k to k+1 (dt in s)."""


class NoFlow(Flow):
    """Still fluid: u_k = 0."""


class ConstantFlow(Flow):
    """A steady flow: u_k = scale * `speed` (px/s) at every step."""

    def __init__(self, *, speed: float, **channel):
        super().__init__(**channel)
        self.constant = float(speed)
        self.speed = self.scale * self.constant

    def reset(self, rng: np.random.Generator) -> None:
        self.speed = self.scale * self.constant


class RecordedFlow(Flow):
    """A flow whose centreline speed is given, step by step (px/s): a recording's measured speed
    replayed (`micropush.calibration`, a workbook replay). After the last value it holds it.

    Args:
        speeds: the centreline speed during each step (px/s), times `scale`.
    """

    def __init__(self, speeds=(0.0,), **channel):
        super().__init__(**channel)
        self.speeds = [float(s) for s in speeds] or [0.0]
        self._k = 0
        self.speed = self.scale * self.speeds[0]

    def reset(self, rng: np.random.Generator) -> None:
        self._k = 0
        self.speed = self.scale * self.speeds[0]

    def advance(self, dt: float) -> None:
        self._k = min(self._k + 1, len(self.speeds) - 1)
        self.speed = self.scale * self.speeds[self._k]


class RelaxationProcess:
    """The paper's bounded relaxation process (model.md section 4), on any scalar.

    A noisy target follows a clipped random walk and the value relaxes toward it:
        x~_{k+1} = clip(x~_k + sigma sqrt(dt) eps_k, low, high),  eps_k ~ N(0, 1)
        x_{k+1}  = clip(x_k + a (x~_{k+1} - x_k), low, high),     a = 1 - exp(-dt / tau)
    with x_0 = x~_0 ~ U[low, high].
    """

    def __init__(self, low: float, high: float, tau: float, sigma: float):
        if not low <= high:
            raise ValueError(f"low={low} must be <= high={high}")
        self.low, self.high, self.tau, self.sigma = float(low), float(high), float(tau), float(sigma)
        self.value = self.target = 0.0
        self._noise: NormalStream | None = None

    def reset(self, rng: np.random.Generator) -> None:
        self._noise = NormalStream(rng, block=1024)
        self.value = self.target = float(rng.uniform(self.low, self.high))

    def advance(self, dt: float) -> float:
        target = self.target + self.sigma * math.sqrt(dt) * self._noise.next()
        self.target = min(max(target, self.low), self.high)
        a = 1.0 - math.exp(-dt / self.tau)
        value = self.value + a * (self.target - self.value)
        self.value = min(max(value, self.low), self.high)
        return self.value


class PoiseuilleFlow(Flow):
    """The paper's time-varying centreline speed: `RelaxationProcess` on u_k, times `scale`.

    Args:
        u_min, u_max: bounds of the centreline speed at scale 1 (px/s).
        tau: relaxation time constant (s).
        sigma: noise intensity of the target at scale 1 (px/s per sqrt(s)).
    """

    def __init__(self, *, u_min: float, u_max: float, tau: float, sigma: float, **channel):
        super().__init__(**channel)
        if not u_min <= u_max:
            raise ValueError(f"flow.u_min={u_min} must be <= flow.u_max={u_max}")
        self.u_min, self.u_max = float(u_min), float(u_max)
        self.tau, self.sigma = float(tau), float(sigma)
        self.process = RelaxationProcess(u_min, u_max, tau, sigma)

    @property
    def target(self) -> float:
        return self.scale * self.process.target

    def reset(self, rng: np.random.Generator) -> None:
        self.process.reset(rng)
        self.speed = self.scale * self.process.value

    def advance(self, dt: float) -> None:
        self.speed = self.scale * self.process.advance(dt)


class TurningPoiseuilleFlow(PoiseuilleFlow):
    """`PoiseuilleFlow` whose axis angle also varies: a second `RelaxationProcess` on the angle
    (deg), about `axis_deg`, bounded by +-`angle_range_deg`, with its own time constant and noise.
    The profile turns with the axis about the point (0, centreline_y).

    Args:
        angle_range_deg: the angle stays within axis_deg +- this (deg).
        angle_tau: relaxation time constant of the angle (s).
        angle_sigma: noise intensity of the angle's target (deg per sqrt(s)).
    """

    def __init__(self, *, angle_range_deg: float, angle_tau: float, angle_sigma: float, **kw):
        super().__init__(**kw)
        self.angle_range_deg, self.angle_tau, self.angle_sigma = float(angle_range_deg), float(angle_tau), float(angle_sigma)
        self.turn = RelaxationProcess(-angle_range_deg, angle_range_deg, angle_tau, angle_sigma)
        self._angle = self.axis_deg

    @property
    def angle_deg(self) -> float:
        return self._angle

    def _set_angle(self, offset_deg: float) -> None:
        self._angle = self.axis_deg + offset_deg
        self.dx, self.dy = math.cos(math.radians(self._angle)), math.sin(math.radians(self._angle))

    def reset(self, rng: np.random.Generator) -> None:
        speed_rng, angle_rng = rng.spawn(2)
        super().reset(speed_rng)
        self.turn.reset(angle_rng)
        self._set_angle(self.turn.value)

    def advance(self, dt: float) -> None:
        super().advance(dt)
        self._set_angle(self.turn.advance(dt))
