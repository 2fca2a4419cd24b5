"""PID pushing controller (model.md section 7): track the push point, gate the push, go round.

Each step, with d = unit(g - p_c) toward the active waypoint g:

- misaligned (the robot-to-cell direction is more than `orbit_angle_deg` off d, e.g. after the
  cell slid past a waypoint and d flipped): go round the cell on a circle of `clearance` px
  surface gap toward the pre-push point, never through the cell (the go-back behaviour);
- otherwise: a PID on e = p* - p_r with p* = p_c - (a_r + a_c) d, plus the feed-forward
  v_push d scaled by the alignment gate: full inside `gate_deg`/2, falling to zero at `gate_deg`.
  The derivative acts on the robot-cell relative velocity v_c - v_r (the rate of e for a slowly
  turning d), not on the moving set-point, which would fight the feed-forward. The integral
  (clamped, anti-windup) absorbs slow drift such as the flow's pull on the robot.
"""

from __future__ import annotations

import math

import numpy as np

from micropush.control.base import Controller
from micropush.control.geometry import alignment_gate, misalignment, orbit_target, unit
from micropush.control.model import NominalModel
from micropush.task.pushing import TaskObservation


def discretised_gain(gain: float, tuned_dt: float, dt: float) -> float:
    """A proportional velocity gain (1/s) tuned at the step `tuned_dt` (s), for the step `dt`: the
    gain whose per-step error contraction gives the tuned one's decay per second. At the tuned
    step, e' = (1 - k t0) e; that is the decay rate a = -ln(1 - k t0) / t0, which at dt is the gain
    (1 - exp(-a dt)) / dt (the matched pole). At the tuned step the gain itself, bit for bit; a
    tuned gain of 1/t0 or more (dead beat or beyond) is dead beat at dt too (1/dt)."""
    if abs(dt - tuned_dt) <= 1e-12 * tuned_dt:
        return gain
    contraction = 1.0 - gain * tuned_dt
    if contraction <= 0.0:
        return 1.0 / dt
    return (1.0 - contraction ** (dt / tuned_dt)) / dt


class PIDController(Controller):
    """Args (px, s, px/s):
        model: the nominal model (radii, the v_max it plans with, the control step dt); the
            envelope clips at the plant's v_max.
        tuned_dt: the control step the gains were tuned at (s); at another step kp and
            orbit_gain are discretised for it (`discretised_gain`), ki and kd (rates and a ratio
            of velocities) kept.
        v_push: feed-forward push speed when aligned (px/s).
        kp (1/s), ki (1/s^2), kd (-): PID gains on the push-point error.
        integral_limit: anti-windup clamp of the integral state (px s).
        gate_deg: alignment angle at which the push feed-forward reaches zero (deg).
        orbit_angle_deg: misalignment beyond which the robot goes round the cell (deg).
        clearance: surface gap of the way round (px).
        orbit_gain: proportional gain toward the next point on the way round (1/s).
        drift_feedforward: add the flow's drift on the cell less its drift on the robot, from the
            drift observer's centreline-speed estimate (`flow_estimate`) through the nominal drift
            model: the robot then follows the cell's drift instead of its own.
    """

    def __init__(
        self,
        *,
        model: NominalModel,
        tuned_dt: float,
        v_push: float,
        kp: float,
        ki: float,
        kd: float,
        integral_limit: float,
        gate_deg: float,
        orbit_angle_deg: float,
        clearance: float,
        orbit_gain: float,
        orbit_step_deg: float,
        drift_feedforward: bool,
    ):
        super().__init__()
        self.drift_feedforward = bool(drift_feedforward)
        self.model = model
        self.R = model.contact_distance
        self.v_max, self.v_push = float(model.v_max), float(v_push)
        self.dt, self.tuned_dt = float(model.dt), float(tuned_dt)
        self.kp, self.ki, self.kd = discretised_gain(float(kp), self.tuned_dt, self.dt), float(ki), float(kd)
        self.integral_limit = float(integral_limit)
        self.gate = math.radians(gate_deg)
        self.orbit_angle = math.radians(orbit_angle_deg)
        self.clearance = float(clearance)
        self.orbit_gain = discretised_gain(float(orbit_gain), self.tuned_dt, self.dt)
        self.orbit_step = math.radians(orbit_step_deg)
        self.integral = np.zeros(2)

    def reset(self, rng: np.random.Generator) -> None:
        self.integral = np.zeros(2)
        self.phase = ""

    def act(self, obs: TaskObservation) -> np.ndarray:
        p_r, p_c = obs.p_r, obs.p_c
        to_goal = obs.goal - p_c
        d = unit(to_goal, fallback=obs.tangent)
        angle = misalignment(p_r, p_c, d)
        if angle > self.orbit_angle:
            self.phase = "around"
            self.integral[:] = 0.0
            target = orbit_target(p_r, p_c, d, self.R + self.clearance, self.orbit_step)
            u = self.orbit_gain * (target - p_r)
        else:
            self.phase = "push"
            err = p_c - self.R * d - p_r
            self.integral = np.clip(self.integral + err * self.dt, -self.integral_limit, self.integral_limit)
            speed = self.v_push * alignment_gate(angle, self.gate)
            u = speed * d + self.kp * err + self.ki * self.integral + self.kd * (obs.v_c - obs.v_r)
        if self.drift_feedforward and math.isfinite(obs.flow_estimate):
            d_r, d_c = self.model.drifts(obs.flow_estimate, p_r, p_c)
            u = u + (d_c - d_r)
        n = math.hypot(u[0], u[1])
        if n > self.v_max:
            u = u * (self.v_max / n)
        self.nominal = u
        return u
