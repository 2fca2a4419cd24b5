"""The plant boundary: what the task, the rollout and the controllers may ask of a plant.

A plant is whatever turns commands into motion and says what was seen: the simulator
(`micropush.sim.simulator.Simulator`), the rig emulator, or a rig itself. Every command reaches
it through one actuation interface (`micropush.sim.actuation.Actuator`: the shared speed
envelope, the command latency, the field it becomes), and what it sees goes through one sensing
chain (`micropush.sensing`: noisy state or rendered frames, then the velocity estimator). Where
the plant knows the truth (a simulation) it says so in `truth()`; a rig returns None there, and
a task on it judges on what was seen.

Units: px, s, px/s, rad.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple, Protocol

import numpy as np


@dataclass(frozen=True)
class Observation:
    """What a controller sees at one step.

    Attributes:
        t: time since reset (s).
        p_r, p_c: seen robot and cell positions (px), shape (2,).
        v_r, v_c: estimated velocities of those positions (px/s).
        heading: robot heading, taken as the commanded field heading (rad).
        flow_speed: measured centreline speed (px/s); controllers use it only if configured to.
        robot_ok, cell_ok: the object was detected in this step's measurement (a camera can miss
            one; then its position is the estimator's prediction).
        flow_estimate: the drift observer's estimate of the centreline speed (px/s;
            `micropush.sensing.observer`), NaN where no observer runs.
    """

    t: float
    p_r: np.ndarray
    p_c: np.ndarray
    v_r: np.ndarray
    v_c: np.ndarray
    heading: float
    flow_speed: float
    robot_ok: bool = True
    cell_ok: bool = True
    flow_estimate: float = math.nan


class TrueState(NamedTuple):  # a tuple: made at every step, so cheap to make
    """What is true at one step, where a plant knows it (px, px/s).

    Attributes:
        robot, cell: true positions (px), as (x, y) tuples.
        contact: the proximity contact indicator I_ct on the true gap.
        cell_drift: the flow's drag on the free cell, c_c u_f(p_c) (px/s).
        flow_speed: the centreline speed acting (px/s).
    """

    robot: tuple[float, float]
    cell: tuple[float, float]
    contact: bool
    cell_drift: tuple[float, float]
    flow_speed: float


class Plant(Protocol):
    """One robot and one cell under a field command.

    Attributes:
        dt: the control interval (s): one `step`.
        t: time since reset (s); steps: steps since reset.
        robot_radius, cell_radius: a_r, a_c (px).
        u_applied: the command applied in the last step, after the envelope and the latency (px/s).
        u_sent: the command sent in the last step, after the envelope, before the latency (px/s):
            what a rig records for the frame.
    """

    dt: float
    t: float
    steps: int
    robot_radius: float
    cell_radius: float
    u_applied: np.ndarray
    u_sent: np.ndarray

    def reset(self, robot: np.ndarray, cell: np.ndarray, rng: np.random.Generator, heading: float = 0.0) -> Observation:
        """Place the bodies (px), start the episode's random streams from `rng`; the first view."""

    def step(self, u: np.ndarray) -> np.ndarray:
        """One control interval under command u (px/s, before the envelope); returns the command applied."""

    def observe(self) -> Observation:
        """What was seen at the current step."""

    def truth(self) -> TrueState | None:
        """What is true at the current step; None where the plant cannot know it (a rig)."""

    def non_finite(self) -> str:
        """The first quantity that is not finite, by name, or "" (NaN and inf end an episode)."""

    def episode_stats(self) -> dict:
        """Columns the plant adds to an episode's row (a camera's tracking account), or {}."""

    def draw_plant(self, ranges: dict, rng: np.random.Generator) -> dict:
        """Draw the plant quantities of `ranges` ({name: (low, high)}: flow_scale, latency_steps,
        gain_factor) for the next episodes from `rng`; returns the draw. A plant that cannot
        (a rig) refuses in one line (ValueError)."""
