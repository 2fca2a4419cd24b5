"""The actuation interface every controller's command goes through.

A controller returns a planar velocity command u (px/s). The shared speed envelope clips its
norm to v_max; the interface then expresses it as a rotating magnetic field with heading psi (rad)
and frequency f (Hz) through the calibration k_f (px/s per Hz).
"""

from __future__ import annotations

import math
from collections import deque

import numpy as np


def envelope(u: np.ndarray, v_max: float, eps: float) -> np.ndarray:
    """Clip a planar command to the shared speed envelope: u * min(1, v_max / (|u| + eps)).

    Args:
        u: command (px/s), shape (2,).
        v_max: envelope radius (px/s).
        eps: regulariser of the norm (px/s).

    Returns:
        The clipped command (px/s), a new float array of shape (2,).
    """
    ux, uy = float(u[0]), float(u[1])
    scale = min(1.0, v_max / (math.hypot(ux, uy) + eps))
    return np.array((ux * scale, uy * scale))


def field_command(ux: float, uy: float, k_f: float, last_heading: float) -> tuple[float, float]:
    """Express an (enveloped) velocity command as a rotating field.

    Args:
        ux, uy: command (px/s).
        k_f: calibration, rolling speed per field frequency (px/s per Hz).
        last_heading: heading (rad) kept when the command is zero, since a zero field has none.

    Returns:
        (heading psi in rad, frequency f in Hz).
    """
    speed = math.hypot(ux, uy)
    heading = math.atan2(uy, ux) if speed > 0.0 else last_heading
    return heading, speed / k_f


class Actuator:
    """The one path every command takes to a plant: the shared envelope, then the command latency
    (the vision-to-coil delay of a real setup), then the field it becomes. The simulator holds one;
    the rig emulator and the served controller use the same class, so no command reaches any plant
    around the envelope.

    Args:
        v_max, eps: the envelope (px/s).
        k_f: field calibration (px/s per Hz).
        latency_steps: d, the command applied at step k is the one computed at step k - d; zero
            commands before the first.
    """

    def __init__(self, v_max: float, eps: float, k_f: float, latency_steps: int):
        if int(latency_steps) != latency_steps or latency_steps < 0:
            raise ValueError(f"simulator.latency_steps={latency_steps!r} is not allowed: must be an integer >= 0")
        self.v_max, self.eps, self.k_f = float(v_max), float(eps), float(k_f)
        self.latency_steps = int(latency_steps)
        # commands that passed the envelope already (the rig emulator, applying a served
        # controller's replies): kept as they are where within v_max, since enveloping twice
        # would shrink a saturated command by a further ~1e-8 of itself
        self.enveloped = False
        self.reset()

    def reset(self, heading: float = 0.0) -> None:
        """Empty the latency pipeline (zero commands) and report `heading` (rad) until a command."""
        self._pending = deque(np.zeros(2) for _ in range(self.latency_steps))
        self.heading, self.frequency = float(heading), 0.0
        self.u_applied = np.zeros(2)
        self.u_sent = np.zeros(2)

    def enveloped_command(self, u: np.ndarray) -> np.ndarray:
        """The command u (px/s) as it leaves the envelope, a new array; nothing is stepped."""
        if self.enveloped and math.hypot(float(u[0]), float(u[1])) <= self.v_max:
            return np.array((float(u[0]), float(u[1])))
        return envelope(u, self.v_max, self.eps)

    def command(self, u: np.ndarray) -> np.ndarray:
        """Take a controller's command u (px/s): envelope, delay; returns the command applied now
        and sets `heading` (rad) and `frequency` (Hz) of the field. `u_sent` keeps the enveloped
        command before the delay: what a rig's log holds for this frame."""
        u = self.u_sent = self.enveloped_command(u)
        if self.latency_steps:
            self._pending.append(u)
            u = self._pending.popleft()
        self.u_applied = u
        self.heading, self.frequency = field_command(float(u[0]), float(u[1]), self.k_f, self.heading)
        return u
