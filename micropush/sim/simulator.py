"""Overdamped robot-cell pushing with near-field damping, touch contact and stick-slip.

Implements model.md sections 1-5 (units px, s, px/s). Per control step (dt = 1/60 s) the command
goes through the shared envelope and the field interface, then `n_sub` substeps integrate:

1. free velocities: robot v_r = v_roll + c_r u_f(p_r) + Brownian, cell v_c = c_c u_f(p_c) + Brownian;
2. gap h = |p_c - p_r| - (a_r + a_c), normal n = (p_c - p_r)/|p_c - p_r|, approach v_n = (v_r - v_c).n;
3. near field (h_touch < h < h_nf, v_n > 0): only phi = h/(h + l) of the approach passes, the rest
   is shared by the mobility weights: v_r -= w_r (1 - phi) v_n n, v_c += w_c (1 - phi) v_n n;
4. touch (h <= h_touch, v_n > 0): the same with phi = 0, plus stick-slip on the tangent: the pair
   sticks (relative tangential speed removed, shared w_r / w_c) while |v_t| <= mu_s v_n, else it
   slips and |v_t| falls by mu_k v_n;
5. positions advance by v dt/n_sub, an overlap is undone in position (split w_r / w_c), walls clip
   (and where a wall holds the cell, the robot alone gives way).

The state is kept as Python floats: a 2-vector in numpy costs more per operation than the whole
scalar update, and the step loop must stay a small fraction of an MPC solve.
"""

from __future__ import annotations

import math

import numpy as np

from micropush.plant import Observation, TrueState
from micropush.seeding import NormalStream
from micropush.sensing.state import StateSensing
from micropush.sim.actuation import Actuator
from micropush.sim.flow import Flow, NoFlow


def substeps_for(interval: float, dt: float, n_sub: int) -> int:
    """The physics substeps of a step of `interval` s for a plant configured with `n_sub` substeps
    of its step `dt` s: the fewest that are no longer than its substep (at least one). The one rule
    for every interval a plant is stepped over: a camera's frame, a recording's frame, each of a
    recording's uneven intervals."""
    return max(1, math.ceil(n_sub * interval / dt - 1e-9))


def mobility_weights(mobility_ratio: float) -> tuple[float, float]:
    """(w_r, w_c) = (ratio / (1 + ratio), 1 / (1 + ratio)) for ratio = mu_r / mu_c: the shares of a
    removed normal approach speed taken by robot and cell (they sum to 1)."""
    return mobility_ratio / (1.0 + mobility_ratio), 1.0 / (1.0 + mobility_ratio)


class Simulator:
    """The physics of one robot and one cell in a channel flow: a plant (`micropush.plant.Plant`).

    Commands reach it through its `Actuator` (envelope, latency, field); what it shows a controller
    comes from its `sensing` (model.md section 5's noisy state by default, or a camera).

    Args (all documented defaults of model.md; px, s, px/s):
        flow: the background flow model.
        dt: control and physics step (s); n_sub: substeps per step.
        half_extent: the workspace is [-half_extent, half_extent]^2 (px).
        robot_radius, cell_radius: a_r, a_c (px).
        v_max, envelope_eps: the shared speed envelope (px/s).
        k_f: nominal field calibration (px/s per Hz); gain_factor: true / nominal gain.
        tau_act: first-order actuation lag (s).
        mobility_ratio: mu_r / mu_c; gives w_r = ratio/(1+ratio), w_c = 1/(1+ratio).
        flow_coupling_robot, flow_coupling_cell: c_r, c_c.
        diffusion_robot, diffusion_cell: Brownian D_r, D_c (px^2/s).
        near_field_gap, lubrication_length, touch_gap: h_nf, l, h_touch (px).
        mu_static, mu_kinetic: friction coefficients.
        contact_gap: proximity gap for the contact indicator I_ct (px).
        position_noise: sensing sigma_p (px); velocity_filter_tau: filter time constant (s).
        latency_steps: d, the command applied at step k is the one computed at step k - d (the
            vision-to-coil delay of a real setup); zero commands before the first.
        sensing: what a controller sees (`micropush.sensing`); None: `StateSensing(position_noise,
            velocity_filter_tau)`.
        speed_map: a calibrated rolling speed against frequency ({freq_hz, speed_px_s} lists, a
            monotone table; `micropush.sim.actuation.SpeedMap`) in place of the proportional k_f;
            None: v = k_f f.
        observer: the drift observer (`micropush.sensing.observer.DriftObserver`) on what the
            sensing measured and the commands applied: `flow_estimate` in the observation; None:
            NaN there.
        predictor: delay compensation (`micropush.sensing.predictor.DelayPredictor`): the seen
            state carried through the sensing's capture lag and the actuator's latency over the
            commands in flight; None: the controller sees the sensing's estimate as it is.
    """

    def __init__(
        self,
        *,
        flow: Flow | None,
        dt: float,
        n_sub: int,
        half_extent: float,
        robot_radius: float,
        cell_radius: float,
        v_max: float,
        envelope_eps: float,
        k_f: float,
        gain_factor: float,
        tau_act: float,
        mobility_ratio: float,
        flow_coupling_robot: float,
        flow_coupling_cell: float,
        diffusion_robot: float,
        diffusion_cell: float,
        near_field_gap: float,
        lubrication_length: float,
        touch_gap: float,
        mu_static: float,
        mu_kinetic: float,
        contact_gap: float,
        position_noise: float,
        velocity_filter_tau: float,
        latency_steps: int,
        speed_map: dict | None,
        sensing=None,
        predictor=None,
        observer=None,
    ):
        self.flow = flow if flow is not None else NoFlow()
        self.dt, self.n_sub = float(dt), int(n_sub)
        self.half_extent = float(half_extent)
        self.a_r, self.a_c = float(robot_radius), float(cell_radius)
        self.v_max, self.envelope_eps = float(v_max), float(envelope_eps)
        self.k_f, self.gain_factor = float(k_f), float(gain_factor)
        self.tau_act = float(tau_act)
        self.w_r, self.w_c = mobility_weights(mobility_ratio)
        self.c_r, self.c_c = float(flow_coupling_robot), float(flow_coupling_cell)
        self.D_r, self.D_c = float(diffusion_robot), float(diffusion_cell)
        self.h_nf, self.ell, self.h_touch = float(near_field_gap), float(lubrication_length), float(touch_gap)
        self.mu_s, self.mu_k = float(mu_static), float(mu_kinetic)
        self.contact_gap = float(contact_gap)
        self.actuator = Actuator(self.v_max, self.envelope_eps, self.k_f, latency_steps, speed_map)
        self.sensing = sensing if sensing is not None else StateSensing(position_noise, velocity_filter_tau)
        self.predictor = predictor
        self.observer = observer

        self.set_interval(self.dt, self.n_sub)
        self._brown: NormalStream | None = None
        self.t = 0.0
        self.steps = 0

    def set_interval(self, dt: float, n_sub: int) -> None:
        """Step the frames that follow over dt (s) in n_sub substeps: a recording's own uneven clock
        replayed frame by frame (micropush.magscope replay); the constructor's dt and n_sub otherwise."""
        self.dt, self.n_sub = float(dt), int(n_sub)
        h = self.dt / self.n_sub
        self._h = h
        self._lag = 1.0 - math.exp(-h / self.tau_act) if self.tau_act > 0 else 1.0
        # Brownian velocity per substep: displacement sqrt(2 D h) xi, so velocity sqrt(2 D / h) xi
        self._b_r = math.sqrt(2.0 * self.D_r / h)
        self._b_c = math.sqrt(2.0 * self.D_c / h)

    # ------------------------------------------------------------------ state
    @property
    def robot_radius(self) -> float:
        return self.a_r

    @property
    def cell_radius(self) -> float:
        return self.a_c

    @property
    def latency_steps(self) -> int:
        """d, the command latency in control steps (the actuator's)."""
        return self.actuator.latency_steps

    @latency_steps.setter
    def latency_steps(self, d: int) -> None:
        self.actuator.latency_steps = int(d)  # takes effect at the next reset

    @property
    def heading(self) -> float:
        """The field heading (rad): the robot's, as the controllers take it."""
        return self.actuator.heading

    @property
    def frequency(self) -> float:
        """The field's rolling frequency (Hz)."""
        return self.actuator.frequency

    @property
    def u_applied(self) -> np.ndarray:
        """The command applied in the last step, after envelope and latency (px/s)."""
        return self.actuator.u_applied

    @property
    def u_sent(self) -> np.ndarray:
        """The command sent in the last step, enveloped, before the latency (px/s)."""
        return self.actuator.u_sent

    def episode_stats(self) -> dict:
        """The sensing's per-episode columns (a camera's tracking errors; none for state sensing)."""
        return self.sensing.episode_stats()

    def truth(self) -> TrueState:
        """The true state of the current step."""
        return TrueState((self.rx, self.ry), (self.cx, self.cy), self.in_contact, self.cell_drift, self.flow.speed)

    @property
    def robot(self) -> np.ndarray:
        """True robot position (px)."""
        return np.array((self.rx, self.ry))

    @property
    def cell(self) -> np.ndarray:
        """True cell position (px)."""
        return np.array((self.cx, self.cy))

    @property
    def gap(self) -> float:
        """True surface gap h (px)."""
        return math.hypot(self.cx - self.rx, self.cy - self.ry) - (self.a_r + self.a_c)

    @property
    def in_contact(self) -> bool:
        """True-state contact indicator I_ct (h <= contact_gap)."""
        return self.gap <= self.contact_gap

    def draw_plant(self, ranges: dict, rng: np.random.Generator) -> dict:
        """Set the plant quantities of `ranges` ({name: (low, high)}) to uniform draws, for the
        next episodes: `flow_scale` (the flow's multiplier), `latency_steps` (an integer in
        [low, high]) and `gain_factor`. Returns what was drawn."""
        drawn = {"flow_scale": float(rng.uniform(*ranges["flow_scale"])),
                 "latency_steps": int(rng.integers(ranges["latency_steps"][0], ranges["latency_steps"][1] + 1)),
                 "gain_factor": float(rng.uniform(*ranges["gain_factor"]))}
        self.flow.scale = drawn["flow_scale"]
        self.latency_steps = drawn["latency_steps"]
        self.gain_factor = drawn["gain_factor"]
        return drawn

    def reset(self, robot: np.ndarray, cell: np.ndarray, rng: np.random.Generator, heading: float = 0.0) -> Observation:
        """Place the bodies and start the random streams of a new episode.

        Args:
            robot, cell: initial true positions (px).
            rng: the episode's physics generator; split into flow, Brownian and sensing streams.
            heading: initial field heading (rad), reported until the first non-zero command.
        """
        flow_rng, brown_rng, sense_rng = rng.spawn(3)
        self.flow.reset(flow_rng)
        self._brown = NormalStream(brown_rng)
        self.place(robot, cell)
        self.vrx = self.vry = 0.0  # lagged rolling velocity (px/s)
        self.actuator.reset(heading)
        self.t = 0.0
        self.steps = 0
        self.n_touch = self.n_stick = self.n_slip = 0  # substep counters of contact regimes
        self.sensing.reset(sense_rng, self)
        if self.observer is not None:
            self.observer.reset(self.dt, self.sensing.capture_lag)
        if self.predictor is not None:  # the latency drawn for this episode (draw_plant) included
            self.predictor.reset(self.sensing.capture_lag + self.actuator.latency_steps * self.predictor.actuator, self.dt)
        self.measure(first=True)
        return self.observe()

    def place(self, robot=None, cell=None) -> None:
        """Move the bodies to true positions (px) without stepping; None leaves one where it is.
        Call `measure(first=True)` after it for a sensed state without stale velocities."""
        if robot is not None:
            self.rx, self.ry = float(robot[0]), float(robot[1])
        if cell is not None:
            self.cx, self.cy = float(cell[0]), float(cell[1])

    @property
    def cell_drift(self) -> tuple[float, float]:
        """The flow's drag on the free cell at its true position this step, c_c u_f(p_c) (px/s):
        what a push must cancel to hold the cell on its line."""
        fx, fy = self.flow.velocity(self.cx, self.cy)
        return self.c_c * fx, self.c_c * fy

    @property
    def cell_xy(self) -> tuple[float, float]:
        """True cell position (px) as a tuple: the cheap form for per-step bookkeeping."""
        return self.cx, self.cy

    @property
    def robot_xy(self) -> tuple[float, float]:
        """True robot position (px) as a tuple."""
        return self.rx, self.ry

    def non_finite(self) -> str:
        """The first state quantity that is not finite (NaN or inf), as a name, or "" if all are:
        positions, velocities, heading, the measurements and the flow speed."""
        seen = self._seen
        o, oc, vr, vc = seen.p_r, seen.p_c, seen.v_r, seen.v_c
        # one sum for the common case: a NaN or inf anywhere makes it non-finite
        if math.isfinite(self.rx + self.ry + self.cx + self.cy + self.vrx + self.vry + self.heading + o[0] + o[1]
                         + oc[0] + oc[1] + vr[0] + vr[1] + vc[0] + vc[1] + self.flow.speed):
            return ""
        named = (("robot position", (self.rx, self.ry)), ("cell position", (self.cx, self.cy)),
                 ("robot velocity", (self.vrx, self.vry)), ("field heading", (self.heading,)),
                 ("flow speed", (self.flow.speed,)), ("measured robot position", o), ("measured cell position", oc),
                 ("measured robot velocity", vr), ("measured cell velocity", vc))
        return next((name for name, values in named if not all(math.isfinite(v) for v in values)), "state")

    # ------------------------------------------------------------------ step
    def step(self, u: np.ndarray) -> np.ndarray:
        """Advance one control step under command u (px/s, before the envelope); returns the command
        applied (through the actuator: enveloped and, with latency, the one computed `latency_steps`
        steps ago)."""
        u = self.actuator.command(u)
        heading = self.actuator.heading
        m = self.actuator.map
        # the proportional map as it always was written (the golden traces are bit for bit)
        g = (self.gain_factor * self.k_f * self.actuator.frequency if m.k_f is not None
             else self.gain_factor * m.speed(self.actuator.frequency))
        tx, ty = g * math.cos(heading), g * math.sin(heading)

        flow, brown = self.flow, self._brown
        h, lag = self._h, self._lag
        w_r, w_c, c_r, c_c = self.w_r, self.w_c, self.c_r, self.c_c
        b_r, b_c = self._b_r, self._b_c
        h_nf, h_touch, ell, mu_s, mu_k = self.h_nf, self.h_touch, self.ell, self.mu_s, self.mu_k
        R = self.a_r + self.a_c
        lim_r, lim_c = self.half_extent - self.a_r, self.half_extent - self.a_c
        rx, ry, cx, cy, vrx, vry = self.rx, self.ry, self.cx, self.cy, self.vrx, self.vry
        for _ in range(self.n_sub):
            vrx += lag * (tx - vrx)
            vry += lag * (ty - vry)
            fr_x, fr_y = flow.velocity(rx, ry)
            fc_x, fc_y = flow.velocity(cx, cy)
            ax = vrx + c_r * fr_x + b_r * brown.next()
            ay = vry + c_r * fr_y + b_r * brown.next()
            bx = c_c * fc_x + b_c * brown.next()
            by = c_c * fc_y + b_c * brown.next()

            dx, dy = cx - rx, cy - ry
            dist = math.hypot(dx, dy)
            gap = dist - R
            if gap < h_nf and dist > 0.0:
                nx, ny = dx / dist, dy / dist
                vn = (ax - bx) * nx + (ay - by) * ny
                if vn > 0.0:
                    touch = gap <= h_touch
                    removed = vn if touch else vn * (1.0 - gap / (gap + ell))
                    ax -= w_r * removed * nx
                    ay -= w_r * removed * ny
                    bx += w_c * removed * nx
                    by += w_c * removed * ny
                    if touch:
                        self.n_touch += 1
                        vt = -(ax - bx) * ny + (ay - by) * nx  # along t = (-n_y, n_x)
                        if abs(vt) <= mu_s * vn:
                            self.n_stick += 1
                            dvt = vt
                        else:
                            self.n_slip += 1
                            dvt = math.copysign(mu_k * vn, vt)
                        ax += w_r * dvt * ny
                        ay -= w_r * dvt * nx
                        bx -= w_c * dvt * ny
                        by += w_c * dvt * nx

            rx += ax * h
            ry += ay * h
            cx += bx * h
            cy += by * h
            dx, dy = cx - rx, cy - ry
            dist = math.hypot(dx, dy)
            over = R - dist
            if over > 0.0 and dist > 0.0:
                nx, ny = dx / dist, dy / dist
                rx -= w_r * over * nx
                ry -= w_r * over * ny
                cx += w_c * over * nx
                cy += w_c * over * ny
            rx = min(max(rx, -lim_r), lim_r)
            ry = min(max(ry, -lim_r), lim_r)
            cx = min(max(cx, -lim_c), lim_c)
            cy = min(max(cy, -lim_c), lim_c)
            if abs(cx) == lim_c or abs(cy) == lim_c:
                # a wall holds the cell: the robot alone gives way
                dx, dy = cx - rx, cy - ry
                dist = math.hypot(dx, dy)
                if 0.0 < dist < R:
                    rx -= (R - dist) * dx / dist
                    ry -= (R - dist) * dy / dist

        self.rx, self.ry, self.cx, self.cy, self.vrx, self.vry = rx, ry, cx, cy, vrx, vry
        self.flow.advance(self.dt)
        self.t += self.dt
        self.steps += 1
        self.measure()
        return u

    # ------------------------------------------------------------------ sensing
    def measure(self, first: bool = False) -> None:
        """Take this step's measurement through `sensing` (`first`: start its estimator afresh,
        zero velocities), kept as `measured`; the controller's view is it carried by the
        predictor, where there is one. `step` and `reset` call it."""
        seen = self.measured = self.sensing.measure(self.rx, self.ry, self.cx, self.cy, first)
        if self.observer is not None:
            self.observer.update(seen.p_r, seen.p_c, self.actuator.u_applied, first)
        if self.predictor is not None:
            if not first:
                self.predictor.record(self.actuator.u_sent)
            seen = self.predictor.predict(seen, self.flow.speed)
        self._seen = seen

    def observe(self) -> Observation:
        """The controllers' view of the current step."""
        seen = self._seen
        return Observation(
            t=self.t,
            p_r=np.array(seen.p_r),
            p_c=np.array(seen.p_c),
            v_r=np.array(seen.v_r),
            v_c=np.array(seen.v_c),
            heading=self.actuator.heading,
            flow_speed=self.flow.speed,
            robot_ok=seen.robot_ok,
            cell_ok=seen.cell_ok,
            flow_estimate=self.observer.flow_speed if self.observer is not None else math.nan,
        )
