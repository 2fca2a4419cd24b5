"""The drift observer: an online estimate of the flow's drift on the robot and the cell, and of the
centreline speed it implies, from the seen motion and the commands applied (docs/model.md 5c).

Contact cannot hide it. The pushing model removes an approach and shares it by the mobility
weights (v_r -= w_r v_n n, v_c += w_c v_n n; the near field and the tangential stick-slip share
theirs the same way), so the weighted velocity m = w_c v_r + w_r v_c is what the free velocities
give, whatever the contact:

    m = w_c (v_roll + d_r) + w_r d_c,   d_c = k d_r,   k = c_c prof(p_c) / (c_r prof(p_r))

(the drift is c u_f(p): the cell's is the robot's scaled by the couplings and the channel's
profile at each). So each frame gives a measurement of the robot's drift,

    d_r = (m_seen - w_c v_roll) / (w_c + w_r k),

with m_seen from the seen displacements over the frame and v_roll the nominal model's rolling
velocity for the command applied over it (the actuation lag on the plant's substeps). A first-order
filter of time constant `tau` (the steady-state Kalman filter of a random-walk drift seen in white
noise) smooths it. The centreline speed has its own filter of the same time constant, on the
measurement U = (m_seen - w_c v_roll).axis / (w_c c_r prof(p_r) + w_r c_c prof(p_c)), which stays
conditioned where either body is near a wall (dividing the drift by c_r prof(p_r) would not). Units: px, s, px/s.
"""

from __future__ import annotations

import math
from collections import deque


class DriftObserver:
    """The flow's drift on robot and cell, estimated a frame at a time.

    Args:
        channel: the nominal channel (`profile(x, y)`, axis `dx`, `dy`).
        coupling_robot, coupling_cell: c_r, c_c of the nominal drift model.
        weights: (w_r, w_c) of the push model.
        tau_act: the actuation lag (s); substeps: the plant's physics substeps per control step.
        tau: the estimate's time constant (s).
    """

    def __init__(self, channel, coupling_robot: float, coupling_cell: float, weights: tuple[float, float],
                 tau_act: float, substeps: int, tau: float):
        if not tau > 0:
            raise ValueError(f"sensing.observer_tau={tau!r} is not allowed: must be > 0 (s)")
        if not coupling_robot > 0:
            raise ValueError("the drift observer needs a nominal model whose robot feels the flow "
                             f"(controller.model.flow_coupling_robot={coupling_robot!r} must be > 0)")
        self.channel, self.c_r, self.c_c = channel, float(coupling_robot), float(coupling_cell)
        self.w_r, self.w_c = float(weights[0]), float(weights[1])
        self.tau_act, self.substeps, self.tau = float(tau_act), int(substeps), float(tau)

    def reset(self, dt: float, lag_frames: int) -> None:
        """A new episode of frames `dt` (s) apart whose positions are `lag_frames` frames old (the
        camera's latency): the command applied over the frame seen is the one applied that many
        steps before the last. Zero drift, the robot at rest."""
        self.dt = float(dt)
        h = self.dt / self.substeps
        self._h, self._lag = h, (1.0 - math.exp(-h / self.tau_act) if self.tau_act > 0 else 1.0)
        self._beta = 1.0 - math.exp(-self.dt / self.tau)
        self._applied: deque = deque(((0.0, 0.0),) * (int(lag_frames) + 1), maxlen=int(lag_frames) + 1)
        self._v = (0.0, 0.0)     # the nominal rolling velocity at the start of the frame seen (px/s)
        self._last = None        # the last seen positions (rx, ry, cx, cy)
        self.drift_r = (0.0, 0.0)
        self.drift_c = (0.0, 0.0)
        self.flow_speed = 0.0

    def update(self, p_r, p_c, u_applied, first: bool = False) -> None:
        """The frame's seen positions (px) and the command applied over the step just ended (px/s)."""
        self._applied.append((float(u_applied[0]), float(u_applied[1])))
        rx, ry, cx, cy = float(p_r[0]), float(p_r[1]), float(p_c[0]), float(p_c[1])
        ux, uy = self._applied[0]  # applied over the frame now seen
        vx, vy = self._v
        sx = sy = 0.0
        for _ in range(self.substeps):
            vx += self._lag * (ux - vx)
            vy += self._lag * (uy - vy)
            sx += vx * self._h
            sy += vy * self._h
        self._v = (vx, vy)
        last, self._last = self._last, (rx, ry, cx, cy)
        if first or last is None:
            return
        ch = self.channel
        prof_r, prof_c = ch.profile(rx, ry), ch.profile(cx, cy)
        k = self.c_c * prof_c / (self.c_r * prof_r) if prof_r > 1e-6 else self.c_c / self.c_r
        dt, w_r, w_c, b = self.dt, self.w_r, self.w_c, self._beta
        # the weighted velocity seen over the frame less what the command rolled the robot
        mx = (w_c * (rx - last[0]) + w_r * (cx - last[2]) - w_c * sx) / dt
        my = (w_c * (ry - last[1]) + w_r * (cy - last[3]) - w_c * sy) / dt
        scale = w_c + w_r * k
        dx = self.drift_r[0] + b * (mx / scale - self.drift_r[0])
        dy = self.drift_r[1] + b * (my / scale - self.drift_r[1])
        self.drift_r, self.drift_c = (dx, dy), (k * dx, k * dy)
        along = w_c * self.c_r * prof_r + w_r * self.c_c * prof_c
        if along > 1e-6:  # both bodies outside the channel: the speed is not seen, it is held
            self.flow_speed += b * ((mx * ch.dx + my * ch.dy) / along - self.flow_speed)
