"""Delay compensation: the estimate carried from a frame's capture to the moment the next command
acts, through the commands already sent (a Smith predictor; docs/model.md section 5b).

A controller that acts at frame k on a frame exposed L frames earlier (the camera's latency),
through an actuator that applies a command d steps after it is sent (the coil's latency), decides
a command for the state at k + d from a view of the state at k - L. Every command applied in
between is known: the ones sent at frames k - L - d ... k - 1. The predictor rolls the nominal
model over them, L + d steps of dt, each command u held over its step:

    rolling:  per substep of h = dt / n_sub, v += (1 - e^(-h/tau)) (u - v), p_r += v h
              (the actuation lag tau, stepped as the plant steps it), plus drift_r(p_r) dt
    cell:     v_c = v_c,seen                            (what it was doing at capture: drift, push)
    touch:    where |p_c - p_r| <= a_r + a_c + h_touch and v_n = (v_r - v_c).n > 0 the approach
              is removed and shared by the mobility weights, v_r -= w_r v_n n, v_c += w_c v_n n
              (the nominal push model of model.md section 7)

and reports the positions and velocities at k + d. The rolling velocity v at capture is itself a
function of the commands alone (the lag filter run over every command applied before it), so it
is carried along, not measured. The cell's seen velocity already holds the push of the capture
time: only a change of the robot's approach pushes it further. drift_r is the flow's drift on the
robot where it is known (the measured centreline speed through the nominal model's channel and
coupling), else zero. Units: px, s, px/s.
"""

from __future__ import annotations

import math
from collections import deque

from micropush.sensing.state import Seen


class DelayPredictor:
    """The nominal model rolled over the commands in flight.

    Args:
        contact_distance: a_r + a_c (px).
        touch_gap: the surface gap within which the robot pushes the cell (px).
        weights: (w_r, w_c), the push model's shares of a removed approach.
        tau_act: the actuation lag (s); 0: the robot rolls at the command at once.
        substeps: the plant's physics substeps per control step (its lag is stepped on them).
        drift: (flow_speed, x, y) -> the robot's drift (px/s) believed at (x, y) for a centreline
            speed, or None where the predictor is given no flow.
        actuator: whether the plant counts the actuator's latency into `frames` (False where the
            controller holds its own pending commands: the delay-aware MPC).
    """

    def __init__(self, contact_distance: float, touch_gap: float, weights: tuple[float, float],
                 tau_act: float, substeps: int, drift=None, actuator: bool = True):
        self.actuator, self.substeps = bool(actuator), int(substeps)
        self.R, self.touch = float(contact_distance), float(contact_distance) + float(touch_gap)
        self.w_r, self.w_c = float(weights[0]), float(weights[1])
        self.tau = float(tau_act)
        self.drift = drift
        self.frames, self.dt = 0, 0.0
        self._sent: deque = deque(maxlen=0)

    def reset(self, frames: int, dt: float) -> None:
        """A new episode: carry each estimate `frames` = L + d steps of `dt` (s) ahead; no command
        was sent before it (zeros), the robot at rest."""
        if int(frames) != frames or frames < 0:
            raise ValueError(f"the predictor's frames={frames!r} is not allowed: an integer >= 0 (latency + actuator latency)")
        self.frames, self.dt = int(frames), float(dt)
        self._sent = deque(((0.0, 0.0),) * self.frames, maxlen=self.frames)
        self._h = self.dt / self.substeps
        self._lag = 1.0 - math.exp(-self._h / self.tau) if self.tau > 0 else 1.0
        self._v = (0.0, 0.0)  # the rolling velocity at capture (px/s)

    def record(self, u_sent) -> None:
        """The command sent at this frame (px/s, enveloped): it acts d steps later. The oldest of
        the window leaves it: it was applied over the step that ended at the capture."""
        if not self.frames:
            return
        ux, uy = self._sent[0]
        vx, vy = self._v
        for _ in range(self.substeps):
            vx += self._lag * (ux - vx)
            vy += self._lag * (uy - vy)
        self._v = (vx, vy)
        self._sent.append((float(u_sent[0]), float(u_sent[1])))

    def predict(self, seen: Seen, flow_speed: float | None = None) -> Seen:
        """`seen` (the estimate at capture) carried `frames` steps ahead; itself where frames is 0."""
        if not self.frames:
            return seen
        rx, ry = seen.p_r
        cx, cy = seen.p_c
        vcx, vcy = seen.v_c
        vx, vy = self._v
        dt, R, touch, w_r, w_c, h, lag, n = self.dt, self.R, self.touch, self.w_r, self.w_c, self._h, self._lag, self.substeps
        drift = self.drift if (self.drift is not None and flow_speed is not None and math.isfinite(flow_speed)) else None
        bx = by = 0.0
        for ux, uy in self._sent:
            # the robot's free displacement over the step
            sx = sy = 0.0
            for _ in range(n):
                vx += lag * (ux - vx)
                vy += lag * (uy - vy)
                sx += vx * h
                sy += vy * h
            if drift is not None:
                fx, fy = drift(flow_speed, rx, ry)
                sx += fx * dt
                sy += fy * dt
            bx, by = vcx, vcy
            nx, ny = cx - rx, cy - ry
            dist = math.hypot(nx, ny)
            if 0.0 < dist <= touch:
                nx, ny = nx / dist, ny / dist
                vn = (sx / dt - bx) * nx + (sy / dt - by) * ny
                if vn > 0.0:
                    sx -= w_r * vn * nx * dt
                    sy -= w_r * vn * ny * dt
                    bx += w_c * vn * nx
                    by += w_c * vn * ny
            rx += sx
            ry += sy
            cx += bx * dt
            cy += by * dt
            # an overlap the step made is undone as the plant undoes it (shared by the weights)
            nx, ny = cx - rx, cy - ry
            dist = math.hypot(nx, ny)
            if 0.0 < dist < R:
                over = (R - dist) / dist
                rx -= w_r * over * nx
                ry -= w_r * over * ny
                cx += w_c * over * nx
                cy += w_c * over * ny
        v_r = [sx / dt, sy / dt]
        return Seen((rx, ry), (cx, cy), v_r, [bx, by], seen.robot_ok, seen.cell_ok)
