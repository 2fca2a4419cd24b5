"""Push geometry shared by the classical controllers: push direction, push point, going around.

To move the cell along d, the robot must touch it at p* = p_c - (a_r + a_c) d. A robot on the
wrong side must not cut straight to p* (it would push the cell backwards): it goes round the
cell on a circle of safe clearance until it is behind, then closes in.
"""

from __future__ import annotations

import math

import numpy as np


def unit(v: np.ndarray, fallback: np.ndarray | None = None) -> np.ndarray:
    n = math.hypot(v[0], v[1])
    if n < 1e-9:
        return np.array((1.0, 0.0)) if fallback is None else fallback
    return v / n


def wrap(angle: float) -> float:
    """Angle wrapped to (-pi, pi]."""
    return math.atan2(math.sin(angle), math.cos(angle))


def misalignment(p_r: np.ndarray, p_c: np.ndarray, d: np.ndarray) -> float:
    """Angle (rad, in [0, pi]) between the robot-to-cell direction and the push direction d."""
    e = unit(p_c - p_r)
    return math.acos(max(-1.0, min(1.0, float(e @ d))))


def orbit_target(p_r: np.ndarray, p_c: np.ndarray, d: np.ndarray, radius: float, max_step: float) -> np.ndarray:
    """Next point on the way round the cell to the pre-push point p_c - radius d.

    Moves along the circle of `radius` (px) about the cell, the shorter way, at most `max_step`
    (rad) of arc ahead of the robot's current bearing, so the path never crosses the cell.
    """
    bearing = math.atan2(p_r[1] - p_c[1], p_r[0] - p_c[0])
    goal = math.atan2(-d[1], -d[0])
    delta = wrap(goal - bearing)
    b = bearing + max(-max_step, min(max_step, delta))
    return p_c + radius * np.array((math.cos(b), math.sin(b)))


def alignment_gate(angle: float, gate: float) -> float:
    """Push-speed factor for a misalignment `angle` (rad): 1 below gate/2, falling linearly to 0 at
    `gate` (rad)."""
    return min(1.0, max(0.0, 2.0 - 2.0 * angle / gate))
