"""The cell-pushing task over a plant (`micropush.plant.Plant`): resets, waypoint progress, termination.

One episode: the cell starts on waypoint i_s, the robot behind it along the local tangent with a
small gap, waypoint i_s + 1 active. Each step the plant advances under the command, the
waypoint index advances on the cell position the task judges on (`judge`: the true one in
simulation, or the seen one, as on a rig), and the episode ends in success (A_k >= N),
failure (|e_k| > e_max) or truncation (k >= K_max), kept distinct. A command or a state that is
not finite ends it as `invalid`, its own outcome: never a success, a failure in every table.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from micropush.plant import Observation, Plant, TrueState
from micropush.task.waypoints import WaypointTracker

SUCCESS, FAILURE, TRUNCATED, INVALID = "success", "failure", "truncated", "invalid"
FAILED = (FAILURE, INVALID)  # what every table counts as a failure


@dataclass(frozen=True)
class TaskObservation(Observation):
    """The sensed state plus the task state a controller may use.

    Attributes:
        waypoints: the episode's (N, 2) waypoints (px); do not modify.
        tangents: their (N, 2) unit tangents (the tracker's); do not modify.
        index: the active waypoint index i_k.
    """

    waypoints: np.ndarray = None
    tangents: np.ndarray = None
    index: int = 0
    closed: bool = True

    @property
    def goal(self) -> np.ndarray:
        """The active waypoint g_k (px)."""
        return self.waypoints[self.index]

    def lookahead(self, k: int) -> np.ndarray:
        """Waypoint k places after the active one (px); an open curve stops at its last."""
        n = len(self.waypoints)
        return self.waypoints[(self.index + k) % n if self.closed else min(self.index + k, n - 1)]

    @property
    def tangent(self) -> np.ndarray:
        """Unit tangent of the active segment i_k -> i_k + 1."""
        return self.tangents[self.index]


@dataclass(frozen=True)
class StepResult:
    """The task's account of one step (true state).

    Attributes:
        advances: waypoint advances this step (Delta n).
        cte: signed cross-track error after the step (px).
        distance: cell distance to the active waypoint after the step (px).
        outcome: "" while running, else "success", "failure", "truncated" or "invalid" (a
            command or state that is not finite: the task's `invalid` names which).
    """

    advances: int
    cte: float
    distance: float
    outcome: str

    @property
    def terminated(self) -> bool:
        return self.outcome in (SUCCESS, FAILURE, INVALID)

    @property
    def truncated(self) -> bool:
        return self.outcome == TRUNCATED


JUDGES = ("truth", "seen")


class PushingTask:
    """Waypoint-following by pushing, on a given plant and base curve.

    Args:
        simulator: the plant (the simulator, or any `Plant`).
        waypoints: the base curve (N, 2) px, centred at the origin.
        reach_radius: r_wp (px). max_cte: e_max (px). max_steps: K_max.
        spawn_gap: robot-cell surface gap at reset (px).
        randomize: training-time resets (random start, centre, scale and pose jitter);
            False gives the deterministic evaluation reset (i_s = 0, no jitter).
        centre_jitter: +- range of the curve centre per axis (px).
        scale_range: [low, high] factor on the curve size.
        pose_jitter: +- range of the robot spawn position per axis (px).
        angle_jitter_deg: +- range of the spawn direction (deg).
        plant_ranges: {flow_scale, latency_steps, gain_factor: [low, high]} drawn at each reset
            (training under stress); None leaves the plant as built.
        closed: the curve is a loop (success: one lap); open: success on reaching its last waypoint.
        judge: "truth" judges progress and failure on the true cell position (simulation); "seen"
            on the position the controller saw, as a rig must (the plant's truth is then only
            recorded).
    """

    def __init__(
        self,
        simulator: Plant,
        waypoints: np.ndarray,
        *,
        reach_radius: float,
        max_cte: float,
        max_steps: int,
        spawn_gap: float,
        randomize: bool,
        centre_jitter: float,
        scale_range: tuple[float, float],
        pose_jitter: float,
        angle_jitter_deg: float,
        plant_ranges: dict | None,
        closed: bool = True,
        judge: str,
    ):
        if judge not in JUDGES:
            raise ValueError(f"task.judge={judge!r} is not allowed: use one of {', '.join(JUDGES)}")
        self.plant = simulator
        self.judge = judge
        self.base_waypoints = np.asarray(waypoints, dtype=float)
        self.reach_radius, self.max_cte, self.max_steps = float(reach_radius), float(max_cte), int(max_steps)
        self.spawn_gap = float(spawn_gap)
        self.randomize = bool(randomize)
        self.centre_jitter = float(centre_jitter)
        self.scale_range = (float(scale_range[0]), float(scale_range[1]))
        self.pose_jitter, self.angle_jitter_deg = float(pose_jitter), float(angle_jitter_deg)
        self.closed = bool(closed)
        self.tracker = WaypointTracker(self.base_waypoints, self.reach_radius, closed=self.closed)
        self.plant_ranges = {k: tuple(v) for k, v in plant_ranges.items()} if plant_ranges else None
        self.outcome = ""
        self.invalid = ""  # what was not finite, in an invalid episode
        self.state: TrueState | None = None  # the plant's truth after the last reset or step

    @property
    def waypoints(self) -> np.ndarray:
        return self.tracker.waypoints

    def reset(self, rng: np.random.Generator) -> TaskObservation:
        """Start an episode; `rng` is the episode's generator (reset draws and physics streams)."""
        # a third child for the plant draws: the first two are the same as without it
        reset_rng, sim_rng, plant_rng = rng.spawn(3)
        if self.plant_ranges:
            self.draw_plant(plant_rng)
        n = len(self.base_waypoints)
        if self.randomize:
            start = int(reset_rng.integers(n))
            scale = reset_rng.uniform(*self.scale_range)
            centre = reset_rng.uniform(-self.centre_jitter, self.centre_jitter, size=2)
            jitter = reset_rng.uniform(-self.pose_jitter, self.pose_jitter, size=2)
            turn = math.radians(reset_rng.uniform(-self.angle_jitter_deg, self.angle_jitter_deg))
        else:
            start, scale, centre, jitter, turn = 0, 1.0, np.zeros(2), np.zeros(2), 0.0
        if not self.closed:
            start = min(start, n - 2)  # an open curve needs a waypoint ahead of the start
        self.tracker = WaypointTracker(self.base_waypoints * scale + centre, self.reach_radius, closed=self.closed)
        self.tracker.reset(start + 1)
        cell = self.tracker.waypoints[start]
        t = self.tracker.tangents[start]
        c, s = math.cos(turn), math.sin(turn)
        back = np.array((c * t[0] - s * t[1], s * t[0] + c * t[1]))
        robot = cell - (self.plant.robot_radius + self.plant.cell_radius + self.spawn_gap) * back + jitter
        self.outcome, self.invalid = "", ""
        self.plant.reset(robot, cell, sim_rng, heading=math.atan2(back[1], back[0]))
        self.state = self.plant.truth()
        return self.observe()

    def draw_plant(self, rng: np.random.Generator) -> dict:
        """The plant's quantities drawn from `plant_ranges` (Simulator.draw_plant); returns the draw."""
        self.drawn = self.plant.draw_plant(self.plant_ranges, rng)
        return self.drawn

    def observe(self) -> TaskObservation:
        o = self.plant.observe()
        return TaskObservation(
            t=o.t, p_r=o.p_r, p_c=o.p_c, v_r=o.v_r, v_c=o.v_c, heading=o.heading, flow_speed=o.flow_speed,
            robot_ok=o.robot_ok, cell_ok=o.cell_ok, flow_estimate=o.flow_estimate, waypoints=self.tracker.waypoints, tangents=self.tracker.tangents, index=self.tracker.index,
            closed=self.tracker.closed,
        )

    def step(self, u: np.ndarray) -> StepResult:
        """Apply command u (px/s) for one step and judge the state `judge` names."""
        if self.outcome:
            raise RuntimeError(f"episode already ended ({self.outcome}); call reset()")
        if not math.isfinite(float(u[0]) + float(u[1])):
            return self._invalid("command")  # never sent: a NaN command would poison the plant
        self.plant.step(u)
        self.state = self.plant.truth()  # non-finite values included: the trace shows them
        bad = self.plant.non_finite()
        if bad:
            return self._invalid(bad)
        cell = self.judged_cell()
        advances = self.tracker.update(cell)
        cte = self.tracker.cross_track(cell)
        if self.tracker.done:
            self.outcome = SUCCESS
        elif abs(cte) > self.max_cte:
            self.outcome = FAILURE
        elif self.plant.steps >= self.max_steps:
            self.outcome = TRUNCATED
        return StepResult(advances, cte, self.tracker.distance(cell), self.outcome)

    def judged_cell(self) -> tuple[float, float]:
        """The cell position (px) the task judges on at the current step (`judge`)."""
        if self.judge == "truth":
            return self.state.cell
        p_c = self.plant.observe().p_c
        return float(p_c[0]), float(p_c[1])

    def _invalid(self, quantity: str) -> StepResult:
        """End the episode on a quantity that is not finite: no progress is judged from it."""
        self.outcome, self.invalid = INVALID, quantity
        return StepResult(0, math.nan, math.nan, INVALID)
