"""The actuation interface every controller's command goes through.

A controller returns a planar velocity command u (px/s). The shared speed envelope clips its
norm to v_max; the interface then expresses it as a rotating magnetic field with heading psi (rad)
and frequency f (Hz) through the plant's speed-frequency map: the proportional k_f (px/s per Hz)
by default, or a calibrated monotone table (`simulator.speed_map`, micropush.calibration.actuation),
whose inverse gives the frequency of a speed.
"""

from __future__ import annotations

import math
from bisect import bisect_left, bisect_right
from collections import deque

import numpy as np


class SpeedMap:
    """Rolling speed against field frequency: a piecewise-linear table (Hz -> px/s), non-decreasing,
    from (0, 0); beyond its last frequency the speed stays at the last value (a plateau).

    `speed(f)` is the plant's; `frequency(v)` its inverse on the monotone part: the lowest frequency
    that gives v (so a flat stretch is entered at its start), the last frequency for v at or beyond
    the top speed. `SpeedMap.linear(k_f)` is the proportional map v = k_f f.
    """

    def __init__(self, freq_hz, speed_px_s, key: str = "simulator.speed_map"):
        f, v = [float(x) for x in freq_hz], [float(x) for x in speed_px_s]
        if len(f) != len(v) or len(f) < 2:
            raise ValueError(f"{key} is not allowed: freq_hz and speed_px_s are lists of one length >= 2 "
                             f"(they have {len(f)} and {len(v)})")
        if not all(math.isfinite(x) for x in f + v):
            raise ValueError(f"{key} is not allowed: it holds a value that is not finite")
        if f[0] != 0.0 or v[0] != 0.0:
            raise ValueError(f"{key} is not allowed: it starts at (0 Hz, 0 px/s), not ({f[0]:g}, {v[0]:g})")
        if any(b <= a for a, b in zip(f, f[1:])) or any(b < a for a, b in zip(v, v[1:])):
            raise ValueError(f"{key} is not allowed: freq_hz must rise and speed_px_s never fall")
        if v[-1] <= 0:
            raise ValueError(f"{key} is not allowed: its top speed is 0 px/s")
        self.freq, self.speeds = f, v
        self.k_f = None

    @classmethod
    def linear(cls, k_f: float) -> "SpeedMap":
        m = cls.__new__(cls)
        m.freq, m.speeds, m.k_f = [0.0, math.inf], [0.0, math.inf], float(k_f)
        return m

    @classmethod
    def of(cls, simulator) -> "SpeedMap":
        """A simulator config's map: its speed_map table, else the proportional k_f."""
        table = simulator.get("speed_map") if hasattr(simulator, "get") else None
        return cls.linear(float(simulator["k_f"])) if table is None else cls(table["freq_hz"], table["speed_px_s"])

    @property
    def top_speed(self) -> float:
        return self.speeds[-1]

    def speed(self, f: float) -> float:
        """px/s at f Hz (|f| for a negative frequency: a field turned the other way rolls the robot back)."""
        if self.k_f is not None:
            return self.k_f * f
        f = abs(f)
        if f >= self.freq[-1]:
            return self.speeds[-1]
        i = bisect_right(self.freq, f) - 1
        f0, f1, v0, v1 = self.freq[i], self.freq[i + 1], self.speeds[i], self.speeds[i + 1]
        return v0 + (v1 - v0) * (f - f0) / (f1 - f0)

    def frequency(self, v: float) -> float:
        """Hz that gives v px/s (v >= 0): the inverse on the monotone part."""
        if self.k_f is not None:
            return v / self.k_f
        if v <= 0.0:
            return 0.0
        if v >= self.speeds[-1]:
            return self.freq[bisect_left(self.speeds, self.speeds[-1])]
        i = bisect_left(self.speeds, v)  # the first knot at or above v; speeds[i - 1] < v
        f0, f1, v0, v1 = self.freq[i - 1], self.freq[i], self.speeds[i - 1], self.speeds[i]
        return f0 + (f1 - f0) * (v - v0) / (v1 - v0)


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


def field_command(ux: float, uy: float, speed_map: SpeedMap, last_heading: float) -> tuple[float, float]:
    """Express an (enveloped) velocity command as a rotating field.

    Args:
        ux, uy: command (px/s).
        speed_map: the plant's speed-frequency map (`SpeedMap.linear(k_f)` for the proportional one).
        last_heading: heading (rad) kept when the command is zero, since a zero field has none.

    Returns:
        (heading psi in rad, frequency f in Hz).
    """
    speed = math.hypot(ux, uy)
    heading = math.atan2(uy, ux) if speed > 0.0 else last_heading
    return heading, speed_map.frequency(speed)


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
        speed_map: a calibrated speed-frequency table ({freq_hz: [...], speed_px_s: [...]}) used in
            place of k_f (None: v = k_f f); v_max must lie within its top speed.
    """

    def __init__(self, v_max: float, eps: float, k_f: float, latency_steps: int, speed_map: dict | None):
        if int(latency_steps) != latency_steps or latency_steps < 0:
            raise ValueError(f"simulator.latency_steps={latency_steps!r} is not allowed: must be an integer >= 0")
        self.v_max, self.eps, self.k_f = float(v_max), float(eps), float(k_f)
        self.map = SpeedMap.linear(k_f) if speed_map is None else SpeedMap(speed_map["freq_hz"], speed_map["speed_px_s"])
        if self.v_max > self.map.top_speed:
            raise ValueError(f"simulator.v_max={self.v_max:g} is not allowed with simulator.speed_map: above its top "
                             f"speed {self.map.top_speed:g} px/s (no frequency rolls the robot that fast)")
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
        self.heading, self.frequency = field_command(float(u[0]), float(u[1]), self.map, self.heading)
        return u
