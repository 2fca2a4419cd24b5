"""Velocity estimators on seen positions, shared by every plant (the simulator's sensing, the
camera, the served controller on a rig's positions).

`VelocityFilter` is model.md section 5's: an exponential filter of finite-difference velocities,
v += beta ((p - p_prev) / dt - v), beta = 1 - exp(-dt / tau). `ConstantVelocityKalman` is the
camera's: a constant-velocity Kalman filter per object that bridges missed frames and predicts
across a known latency. Units: px, s, px/s.
"""

from __future__ import annotations

import math

import numpy as np


class VelocityFilter:
    """Exponentially filtered finite-difference velocity of one or more 2-D points.

    Args:
        tau: filter time constant (s); 0 takes the raw finite difference.
        dt: the interval between measurements (s).
        points: how many points are filtered together (2: robot and cell).
    """

    def __init__(self, tau: float, dt: float, points: int = 2):
        self.tau, self.dt, self.points = float(tau), float(dt), int(points)
        self.beta = 1.0 - math.exp(-self.dt / self.tau) if self.tau > 0 else 1.0
        self.reset([0.0] * (2 * self.points))

    def reset(self, p: list[float]) -> None:
        """Start afresh at positions p = [x0, y0, x1, y1, ...] (px) with zero velocities."""
        self.p = list(p)
        self.v = [0.0] * len(self.p)

    def update(self, p: list[float], frames: int = 1) -> list[float]:
        """Take the next positions (px; the list is kept, not copied: pass a fresh one), `frames`
        intervals after the last (a served controller's missed frames); returns the filtered
        velocities [vx0, vy0, ...] (px/s)."""
        b, dt, v, q = self.beta, self.dt, self.v, self.p
        if frames != 1:  # the filter's own step over the longer interval
            dt = frames * self.dt
            b = 1.0 - math.exp(-dt / self.tau) if self.tau > 0 else 1.0
        for i in range(len(v)):
            v[i] += b * ((p[i] - q[i]) / dt - v[i])
        self.p = p
        return v


class ConstantVelocityKalman:
    """A constant-velocity Kalman filter of one 2-D point (state x, y, vx, vy).

    The axes are independent and share their noise, so one 2x2 covariance [[p, c], [c, v]] of
    (position, velocity) serves both: a handful of float operations a frame. A missed measurement
    is bridged by the prediction alone; `latency` frames of a known delay by predicting ahead.

    Args:
        dt: frame interval (s).
        accel_sigma: white-acceleration process noise (px/s^2): how fast the velocity may change.
        meas_sigma: default position measurement noise (px), for a locate without its own.
    """

    def __init__(self, dt: float, accel_sigma: float, meas_sigma: float):
        self.dt, self.q, self.r = float(dt), float(accel_sigma) ** 2, float(meas_sigma) ** 2
        self.x = np.zeros(4)
        self.p = self.c = 0.0
        self.v = 1.0

    def reset(self, p: tuple[float, float], pos_sigma: float = 1.0, vel_sigma: float = 50.0) -> None:
        """Start at position p (px) with zero velocity and these uncertainties (px, px/s)."""
        self.x = np.array((float(p[0]), float(p[1]), 0.0, 0.0))
        self.p, self.c, self.v = pos_sigma ** 2, 0.0, vel_sigma ** 2

    def predict(self) -> None:
        """Advance one frame: x += v dt; P = F P F' + Q (white acceleration)."""
        dt, q = self.dt, self.q
        self.x[0] += self.x[2] * dt
        self.x[1] += self.x[3] * dt
        p, c, v = self.p, self.c, self.v
        self.p = p + 2.0 * c * dt + v * dt * dt + q * dt ** 4 / 4.0
        self.c = c + v * dt + q * dt ** 3 / 2.0
        self.v = v + q * dt * dt

    def update(self, z: tuple[float, float], sigma: float | None = None) -> None:
        """Fuse a position measurement z (px) with noise sigma (px; None: meas_sigma)."""
        r = self.r if sigma is None else float(sigma) ** 2
        s = self.p + r
        kp, kv = self.p / s, self.c / s
        for i in (0, 1):
            innov = float(z[i]) - self.x[i]
            self.x[i] += kp * innov
            self.x[i + 2] += kv * innov
        p, c, v = self.p, self.c, self.v
        self.p, self.c, self.v = (1.0 - kp) * p, (1.0 - kp) * c, v - kv * c

    def ahead(self, frames: int) -> tuple[np.ndarray, np.ndarray]:
        """Position (px) and velocity (px/s) predicted `frames` frames ahead, the state unchanged."""
        return self.x[:2] + self.x[2:] * (frames * self.dt), self.x[2:].copy()
