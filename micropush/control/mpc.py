"""Contact-aware pushing MPC (model.md section 7), built once and stepped (do-mpc style).

Each step the controller decides a phase from the sensed geometry, fills the parameters of one
convex problem (`PushProblem`) and applies the first command of the plan:

- "around": the robot is more than `orbit_angle_deg` off the push direction d (e.g. the cell slid
  past its waypoint). The robot plans toward the next point on a circle round the cell (as the
  PID does), the cell is predicted still (n = 0), and a half-plane through the robot's current
  bearing keeps the plan off the cell: it never pushes from the wrong side.
- "approach": behind the cell but not yet within `contact_gap`: plan to the push point.
- "push": in contact (the contact estimate); the cell is predicted with the linearised push model
  along the sensed normal, its reference runs along the waypoints ahead at `v_ref` scaled by the
  alignment gate, and the robot is kept behind it on the line to the goal, p_c - (a_r + a_c) d.

`flow_model: measured` uses the measured centreline speed (`observed`: the drift observer's
estimate of it, `micropush.sensing.observer`, what a rig without a flow sensor has): the drifts
enter the predictions, and,
because a frozen normal cannot turn the push, the push direction itself is turned so that the
cell's velocity, drift included, points at the goal. `flow_model: none` is the paper's nominal MPC.

A solve that fails or is inaccurate falls back to the previous plan shifted by one step, then to
the PID law; `episode_stats()` counts both.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import replace

import numpy as np

from micropush.control.base import Controller
from micropush.control.geometry import alignment_gate, orbit_target, unit
from micropush.control.model import NominalModel
from micropush.control.mpc_problem import CondensedFastPath, PushParams, PushProblem, Weights
from micropush.control.pid import PIDController
from micropush.sensing.predictor import DelayPredictor
from micropush.sensing.state import Seen
from micropush.sim.actuation import envelope
from micropush.task.pushing import TaskObservation

FLOW_MODELS = ("none", "measured", "observed")


def flow_aware_direction(to_goal: np.ndarray, drift: np.ndarray, push_speed: float) -> np.ndarray:
    """Unit push direction d such that push_speed d + drift points along `to_goal` (px/s).

    Solves |lam g - drift| = push_speed for the largest lam >= 0 (g = unit(to_goal)); if the drift
    is too strong for that, pushes straight against its cross-goal part.
    """
    g = unit(to_goal)
    along = float(g @ drift)
    disc = along * along - float(drift @ drift) + push_speed * push_speed
    if disc < 0.0:
        return unit(-(drift - along * g), fallback=g)
    lam = along + math.sqrt(disc)
    return unit(lam * g - drift, fallback=g)


def control_step_rule(horizon: int, model_dt: float, tuned_dt: float, dt: float) -> tuple[int, float]:
    """(H, model step in s) at the control step dt of a horizon and model step tuned at the control
    step tuned_dt: the model step keeps its ratio to the control step, and the horizon is the
    fewest model steps that span the tuned horizon's time H * model_dt. At the tuned step, the
    tuned values (60 Hz: 6 steps of 1/60 s; 24 fps: 3 steps of 1/24 s)."""
    if abs(dt - tuned_dt) <= 1e-12 * tuned_dt:
        return horizon, model_dt
    step = model_dt * dt / tuned_dt
    return max(1, math.ceil(horizon * model_dt / step - 1e-9)), step


class MPCController(Controller):
    """Args (px, s, px/s):
        model: the nominal model: geometry, the v_max of the cone |u_t| <= v_max, the push
            model's mobility weights, the drift model (flow couplings, channel) used when
            flow_model is "measured", and the control step of the fallback PID.
        horizon: H model steps; model_dt: length of one (s); both as tuned at the control step
            tuned_dt (s). At the control step model.dt they become (`control_step_rule`): the
            model step keeps its ratio to the control step, model_dt * dt / tuned_dt, and the
            horizon the fewest model steps that span the tuned horizon's time; at the tuned
            step, the values themselves.
        weight_cell, weight_robot, weight_effort, weight_smooth: the cost weights.
        v_ref: speed of the cell reference along the waypoints when aligned (px/s).
        path_points: waypoints ahead that the reference may run along.
        aim_distance: the push direction d points at the path this far (px) from the cell; 0 aims
            at the active waypoint itself.
        return_gain: bringing a cell back to a waypoint it slid past, the reference speed is at most
            this gain times the distance (1/s), so it stops on the waypoint instead of overshooting.
        gate_deg, orbit_angle_deg, clearance, orbit_step_deg: the push gate and going round, as in
            the PID (deg, px).
        contact_gap: sensed gap below which the controller reports contact and pushes (px).
        flow_model: "none", "measured" (the measured centreline speed) or "observed" (the drift
            observer's estimate; a run without the observer is refused).
        fast_path: solve with `CondensedFastPath` (True) or through cvxpy's `solve` (False).
        delay_aware: the commands it sent in the last model.latency_steps steps are fixed inputs
            of its prediction: they are applied before its next command acts. With its linear
            model and those inputs fixed, the horizon's first d states are known and their costs
            constant, so the problem is the same MPC started from the state they lead to (its push
            model rolled over them: `micropush.sensing.predictor`), its smoothness term taken
            against the last of them; the run's delay predictor then leaves the actuator's latency
            to it (`micropush.build.build_predictor`).
        solver_max_iter: Clarabel's iteration limit; solver_tol: its gap and feasibility tolerance.
        fallback: the gains of the PID it falls back to once no plan is left (`PIDController`'s
            v_push, kp, ki, kd, integral_limit, orbit_gain).
    """

    def __init__(
        self,
        *,
        model: NominalModel,
        tuned_dt: float,
        horizon: int,
        model_dt: float,
        weight_cell: float,
        weight_robot: float,
        weight_effort: float,
        weight_smooth: float,
        v_ref: float,
        path_points: int,
        aim_distance: float,
        return_gain: float,
        gate_deg: float,
        orbit_angle_deg: float,
        clearance: float,
        orbit_step_deg: float,
        contact_gap: float,
        flow_model: str,
        fast_path: bool,
        delay_aware: bool,
        solver_max_iter: int,
        solver_tol: float,
        fallback: Mapping[str, float],
    ):
        super().__init__()
        if flow_model not in FLOW_MODELS:
            raise ValueError(f"controller.flow_model={flow_model!r} is not allowed: must be one of {', '.join(FLOW_MODELS)}")
        self.model = model
        self.R = model.contact_distance
        self.v_max = float(model.v_max)
        self.w_r, self.w_c = model.weights
        self.tuned_dt = float(tuned_dt)
        self.H, self.model_dt = control_step_rule(int(horizon), float(model_dt), self.tuned_dt, float(model.dt))
        self.v_ref, self.path_points = float(v_ref), int(path_points)
        self.aim_distance = float(aim_distance)
        self.return_gain = float(return_gain)
        self.gate = math.radians(gate_deg)
        self.orbit_angle = math.radians(orbit_angle_deg)
        self.clearance, self.orbit_step = float(clearance), math.radians(orbit_step_deg)
        self.contact_gap = float(contact_gap)
        self.flow_model = flow_model
        weights = Weights(weight_cell, weight_robot, weight_effort, weight_smooth)
        self.problem = PushProblem(self.H, self.model_dt, self.v_max, self.w_r, self.w_c, weights)
        settings = {"max_iter": int(solver_max_iter), "tol_gap_abs": solver_tol, "tol_gap_rel": solver_tol,
                    "tol_feas": solver_tol}
        self.solver_opts = settings
        self.fast = CondensedFastPath(self.problem, settings) if fast_path else None
        self.pid = PIDController(model=model, tuned_dt=tuned_dt, **fallback, drift_feedforward=False, gate_deg=gate_deg, orbit_angle_deg=orbit_angle_deg,
                                 clearance=clearance, orbit_step_deg=orbit_step_deg)
        self.contact = False
        self.delay_aware = bool(delay_aware)
        self.latency = int(model.latency_steps) if self.delay_aware else 0
        # its own push model over the pending commands, the lag stepped once a step (it knows no substeps)
        self._pending = DelayPredictor(self.R, self.contact_gap, (self.w_r, self.w_c), model.tau_act, 1,
                                       model.robot_drift if flow_model != "none" else None)
        # constants of every step (tuples: read-only), built once, not per call
        self._steps = np.arange(1, self.H + 1)
        self._ahead = np.arange(self.path_points)
        self._zeros2_values = (0.0, 0.0)
        # a bound no displacement within the horizon can reach: the half-plane is off
        self._no_plane_values = (-(self.v_max * self.model_dt * self.H + 1.0),) * self.H
        self.reset(np.random.default_rng(0))

    def reset(self, rng: np.random.Generator) -> None:
        self._pending.reset(self.latency, self.model.dt)
        self.pid.reset(rng)
        self._path_waypoints, self._path_index = None, -1
        self.u_prev = np.zeros(2)
        self.plan: np.ndarray | None = None
        self.plan_age = 0
        self.fallbacks = 0
        self.fallbacks_pid = 0
        self.solves = 0
        self.contact = False
        self.phase = ""

    def episode_stats(self) -> dict:
        return {"fallbacks": self.fallbacks, "fallbacks_pid": self.fallbacks_pid}

    # ------------------------------------------------------------------ references
    def drifts(self, obs: TaskObservation) -> tuple[np.ndarray, np.ndarray]:
        """Predicted flow drift of robot and cell (px/s) from the measured (or observed) centreline speed."""
        if self.flow_model == "none":
            return self._zeros2_values, self._zeros2_values
        return self.model.drifts(self.flow_speed(obs), obs.p_r, obs.p_c)

    def flow_speed(self, obs: TaskObservation) -> float:
        """The centreline speed its flow model reads (px/s)."""
        return obs.flow_estimate if self.flow_model == "observed" else obs.flow_speed

    def path(self, obs: TaskObservation) -> tuple[list, list]:
        """The polyline p_c -> g_k -> g_k+1 -> ... (`path_points` waypoints) as [x, y] rows and its
        arc lengths (px), in plain lists (read point by point: see `path_point`)."""
        self._waypoints_ahead(obs)
        return self._path(*obs.p_c.tolist())

    def _path(self, cx: float, cy: float) -> tuple[list, list]:
        """`path` from the cell's position (px) and the waypoints kept by `_waypoints_ahead`."""
        tail = self._path_tail
        first = math.hypot(tail[0][0] - cx, tail[0][1] - cy)
        return [[cx, cy], *tail], [0.0, *[first + c for c in self._path_tail_cum]]

    def _waypoints_ahead(self, obs: TaskObservation) -> None:
        """Keeps the waypoints ahead (`path`'s tail, its arc lengths, the active one and the next)."""
        # they only change with the active index: kept until it does (the episode's waypoints are
        # one array, replaced, never modified, at each reset)
        if obs.waypoints is not self._path_waypoints or obs.index != self._path_index:
            n = len(obs.waypoints)
            idx = (obs.index + self._ahead) % n if obs.closed else np.minimum(obs.index + self._ahead, n - 1)
            tail = obs.waypoints[idx]
            d = tail[1:] - tail[:-1]
            self._path_tail = tail.tolist()
            self._path_tail_cum = np.concatenate(((0.0,), np.cumsum(np.hypot(d[:, 0], d[:, 1])))).tolist()
            self._goal_next = (obs.goal.tolist(), obs.lookahead(1).tolist())
            self._path_waypoints, self._path_index = obs.waypoints, obs.index

    @staticmethod
    def path_point(path: tuple[list, list], s: float | list):
        """The point (x, y) at arc length s (px) along a `path` (clipped at its end), or a list of
        them for a list of s: a walk along the few segments, in floats (two np.interp calls and
        their arrays cost more than the whole walk)."""
        pts, arc = path
        one = not isinstance(s, (list, tuple, np.ndarray))
        out, i, last, end = [], 1, len(arc) - 1, arc[-1]
        for si in ([s] if one else s):
            si = 0.0 if si < 0.0 else (end if si > end else si)
            if si < arc[i - 1]:
                i = 1
            while i < last and si > arc[i]:
                i += 1
            a0, a1 = arc[i - 1], arc[i]
            f = (si - a0) / (a1 - a0) if a1 > a0 else 1.0
            (x0, y0), (x1, y1) = pts[i - 1], pts[i]
            out.append((x0 + f * (x1 - x0), y0 + f * (y1 - y0)))
        return out[0] if one else out

    def parameters(self, obs: TaskObservation) -> tuple[str, PushParams]:
        """The phase ("around", "approach" or "push") for the sensed state and the problem's
        parameter values in it; no state changes. Values constant over the horizon (the cell held
        still, the robot's offset) are given once, shape (2,): `PushParams` broadcasts them.
        Computed in plain floats, and values built here are tuples and lists rather than arrays:
        the step is some hundred scalar operations, which numpy's per-call cost would multiply."""
        p_r, p_c = obs.p_r, obs.p_c
        (rx, ry), (cx, cy) = p_r.tolist(), p_c.tolist()
        v_r, v_c = self.drifts(obs)
        self._waypoints_ahead(obs)
        (gx, gy), (hx, hy) = self._goal_next
        wx, wy = gx - cx, gy - cy  # to the waypoint
        to_goal = math.hypot(wx, wy)
        # a cell that slid past its waypoint (which is now behind it along the curve) is brought
        # straight back to it, slowly; otherwise aim along the path a little beyond the waypoint:
        # at 2-4 px, its direction swings with the sensing noise and the robot chases it sideways.
        # The polyline ahead is built only where it is read (an aim point or reference point beyond
        # the waypoint); on the segment to the waypoint they are in its direction.
        path = None
        going_back = wx * (hx - gx) + wy * (hy - gy) < 0.0
        tx, ty = wx, wy  # to the aim point
        if self.aim_distance > to_goal and not going_back:
            path = self._path(cx, cy)
            ax, ay = self.path_point(path, self.aim_distance)
            tx, ty = ax - cx, ay - cy
        if self.flow_model != "none":
            dx, dy = flow_aware_direction(np.array((tx, ty)), v_c, self.w_c * self.v_max).tolist()
        else:
            norm = math.hypot(tx, ty)
            (dx, dy) = (tx / norm, ty / norm) if norm >= 1e-9 else obs.tangent.tolist()
        ex, ey = cx - rx, cy - ry  # robot to cell
        dist = math.hypot(ex, ey)
        nx, ny = (ex / dist, ey / dist) if dist >= 1e-9 else (1.0, 0.0)
        angle = math.acos(max(-1.0, min(1.0, nx * dx + ny * dy)))  # geometry.misalignment
        u_prev, zeros2, no_plane = self.u_prev, self._zeros2_values, self._no_plane_values
        if angle > self.orbit_angle:
            d = np.array((dx, dy))
            target = orbit_target(p_r, p_c, d, self.R + self.clearance, self.orbit_step)
            m = unit(p_r - p_c)
            # the half-plane through the robot's bearing: no closer to the cell than now (or R + 0.5),
            # as a bound on m . (own displacement) once the known start and drift are taken out
            plane = float(m @ p_c) + min(self.R + 0.5, float(m @ (p_r - p_c)))
            b = plane - float(m @ p_r) - float(m @ v_r) * self.model_dt * self._steps
            return "around", PushParams(p_r, p_c, zeros2, p_c, target - p_c, m, b, u_prev, v_r, v_c)
        offset = (-self.R * dx, -self.R * dy)
        if dist - self.R > self.contact_gap:
            p_c = (cx, cy)
            return "approach", PushParams((rx, ry), p_c, zeros2, p_c, offset, zeros2, no_plane, u_prev, v_r, v_c)
        step = self.v_ref * alignment_gate(angle, self.gate) * self.model_dt
        if going_back:
            step = min(step, self.return_gain * to_goal * self.model_dt)
            ux, uy = (wx / to_goal, wy / to_goal) if to_goal >= 1e-9 else (1.0, 0.0)
            ref = []
            for k in range(1, self.H + 1):
                s = min(step * k, to_goal)
                ref.append((cx + s * ux, cy + s * uy))
        elif step * self.H <= to_goal:  # the whole reference before the waypoint
            fx, fy = step * wx / to_goal, step * wy / to_goal
            ref = [(cx + k * fx, cy + k * fy) for k in range(1, self.H + 1)]
        else:
            # the points before the waypoint with the walk's own arithmetic on its first segment
            # (the same floats), the walk itself only for the points beyond
            ref, k = [], 1
            while step * k <= to_goal:
                f = step * k / to_goal
                ref.append((cx + f * wx, cy + f * wy))
                k += 1
            ref += self.path_point(path or self._path(cx, cy), [step * j for j in range(k, self.H + 1)])
        return "push", PushParams((rx, ry), (cx, cy), (nx, ny), ref, offset, zeros2, no_plane, u_prev, v_r, v_c)

    def set_time_limit(self, seconds: float) -> None:
        """Bound each solve's time (s; Clarabel's time_limit, a served controller's budget): a solve
        that reaches it falls back as a failed one does. A solve within it is unchanged."""
        self.solver_opts["time_limit"] = float(seconds)
        if self.fast is not None:
            self.fast.set_settings(time_limit=float(seconds))

    # ------------------------------------------------------------------ step
    def solve(self, values: PushParams) -> tuple[str, np.ndarray | None]:
        if self.fast is not None:
            return self.fast.solve(values)
        self.problem.set(values)
        return self.problem.solve(**self.solver_opts)

    def act(self, obs: TaskObservation) -> np.ndarray:
        if self.latency:  # from the state its pending commands lead to
            ahead = self._pending.predict(Seen(obs.p_r, obs.p_c, obs.v_r, obs.v_c), self.flow_speed(obs))
            obs = replace(obs, p_r=np.array(ahead.p_r), p_c=np.array(ahead.p_c), v_r=np.array(ahead.v_r),
                          v_c=np.array(ahead.v_c))
        u = self._act(obs)
        if self.latency:
            self._pending.record(envelope(u, self.v_max, self.model.envelope_eps))
        return u

    def _act(self, obs: TaskObservation) -> np.ndarray:
        self.phase, values = self.parameters(obs)
        self.contact = self.phase == "push"
        status, plan = self.solve(values)
        self.solves += 1
        if plan is not None:
            self.plan, self.plan_age = plan, 0
            u = plan[0]
        elif self.plan is not None and self.plan_age + 1 < self.H:
            self.fallbacks += 1
            self.plan_age += 1
            u = self.plan[self.plan_age]
        else:
            self.fallbacks += 1
            self.fallbacks_pid += 1
            self.plan = None
            u = self.pid.act(obs)
        u = np.asarray(u, dtype=float)
        self.u_prev = u
        self.nominal = u
        return u
