"""Waypoint progression and the signed cross-track error (the paper's Sec. II-B/C)."""

from __future__ import annotations

import math

import numpy as np

from micropush.task.curves import tangents


def signed_cte(px: float, py: float, wx: float, wy: float, tx: float, ty: float) -> float:
    """Signed cross-track error (px) of the point (px, py) from the waypoint (wx, wy) on the
    segment of unit tangent (tx, ty): (p - w) . n with n = [-t_y, t_x] (positive left of travel)."""
    return (px - wx) * -ty + (py - wy) * tx


class WaypointTracker:
    """Active waypoint index i_k and cumulative advances A_k along a closed (or open) waypoint list.

    A waypoint is reached when the cell centre is within `reach_radius` (px); the index then
    advances, as many times in one step as consecutive waypoints are reached.

    Args:
        waypoints: (N, 2) px.
        reach_radius: r_wp (px).
        target: A_target, advances that count as success (default N, one lap; open: to the end).
        closed: the list is a loop; an open one ends at its last waypoint (no wrap-around).
    """

    def __init__(self, waypoints: np.ndarray, reach_radius: float, target: int | None = None,
                 closed: bool = True):
        self.waypoints = np.asarray(waypoints, dtype=float)
        self.n = len(self.waypoints)
        self.closed = bool(closed)
        self.tangents = tangents(self.waypoints, self.closed)
        self.r_wp = float(reach_radius)
        self.target = self.n if target is None else int(target)
        self._wp = self.waypoints.tolist()
        self._tn = self.tangents.tolist()
        self.reset(1)

    def reset(self, index: int) -> None:
        """Make waypoint `index` active and zero the advance counter (open: the target becomes the
        waypoints left to the end)."""
        self.index = int(index) % self.n if self.closed else min(int(index), self.n - 1)
        self.advances = 0
        if not self.closed:
            self.target = self.n - self.index

    @property
    def goal(self) -> np.ndarray:
        """The active waypoint g_k (px)."""
        return self.waypoints[self.index]

    @property
    def tangent(self) -> np.ndarray:
        """Unit tangent of the active segment i_k -> i_k + 1."""
        return self.tangents[self.index]

    @property
    def done(self) -> bool:
        return self.advances >= self.target

    def update(self, cell: np.ndarray | tuple[float, float]) -> int:
        """Advance past every consecutively reached waypoint; returns the number of advances."""
        cx, cy = float(cell[0]), float(cell[1])
        advanced = 0
        while self.advances < self.target:
            wx, wy = self._wp[self.index]
            if not math.hypot(cx - wx, cy - wy) <= self.r_wp:  # written so that a NaN position reaches nothing
                break
            self.advances += 1
            if self.closed:
                self.index = (self.index + 1) % self.n
            elif self.index < self.n - 1:
                self.index += 1
            advanced += 1
        return advanced

    def cross_track(self, cell: np.ndarray | tuple[float, float]) -> float:
        """Signed CTE e_k = (p_c - w_i) . n_k (px), n_k = [-t_y, t_x] (positive left of travel)."""
        wx, wy = self._wp[self.index]
        tx, ty = self._tn[self.index]
        return signed_cte(float(cell[0]), float(cell[1]), wx, wy, tx, ty)

    def distance(self, cell: np.ndarray | tuple[float, float]) -> float:
        """Distance of the cell to the active waypoint (px)."""
        wx, wy = self._wp[self.index]
        return math.hypot(float(cell[0]) - wx, float(cell[1]) - wy)
