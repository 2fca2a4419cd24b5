"""Closed reference curves sampled as waypoints (px), centred at the origin.

Each function returns an (N, 2) float array ordered along the direction of travel.
"""

from __future__ import annotations

import numpy as np


def _check_n(n_waypoints: int) -> int:
    if int(n_waypoints) != n_waypoints or n_waypoints < 3:
        raise ValueError(f"curve.n_waypoints={n_waypoints} is not allowed: need an integer >= 3")
    return int(n_waypoints)


def circle(n_waypoints: int = 140, radius: float = 90.0) -> np.ndarray:
    """Circle of `radius` px, counter-clockwise from (radius, 0)."""
    n = _check_n(n_waypoints)
    t = 2.0 * np.pi * np.arange(n) / n
    return radius * np.stack([np.cos(t), np.sin(t)], axis=1)


def clover(n_waypoints: int = 140, a: float = 50.0, b: float = 50.0) -> np.ndarray:
    """Two orthogonal lemniscates joined at the origin (the paper's training curve).

    gamma0(t) = [a sin t, b sin t cos t] for t in [0, 2 pi), then R90 gamma0(t); half of the
    waypoints on each, both starting at the origin, so the lap turns 90 degrees at each junction.
    """
    n = _check_n(n_waypoints)
    if n % 2:
        raise ValueError(f"curve.n_waypoints={n} is not allowed for clover: need an even number (half per lobe pair)")
    t = 2.0 * np.pi * np.arange(n // 2) / (n // 2)
    g0 = np.stack([a * np.sin(t), b * np.sin(t) * np.cos(t)], axis=1)
    g1 = np.stack([-g0[:, 1], g0[:, 0]], axis=1)  # R90 [x, y] = [-y, x]
    return np.concatenate([g0, g1])


def square(n_waypoints: int = 140, side: float = 150.0) -> np.ndarray:
    """Square of `side` px, counter-clockwise from the corner (side/2, -side/2); corners are waypoints."""
    n = _check_n(n_waypoints)
    if n % 4:
        raise ValueError(f"curve.n_waypoints={n} is not allowed for square: need a multiple of 4")
    m, h = n // 4, side / 2.0
    s = np.arange(m) / m
    corners = np.array([[h, -h], [h, h], [-h, h], [-h, -h]])
    sides = [corners[i] + s[:, None] * (corners[(i + 1) % 4] - corners[i]) for i in range(4)]
    return np.concatenate(sides)


def tangents(waypoints: np.ndarray) -> np.ndarray:
    """Unit tangent of segment i -> i+1 (mod N) for each waypoint, shape (N, 2)."""
    d = np.roll(waypoints, -1, axis=0) - waypoints
    return d / np.linalg.norm(d, axis=1, keepdims=True)
