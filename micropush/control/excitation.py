"""The excitation protocol: the commands to run on a rig so that a calibration can identify it.

A held command (the lab's 0.5 s constant-frequency segments) shows the rolling gain but not the
latency or the lag: a step response is one event per segment, and a latency of a few frames hides
in the lag's rise. This protocol cycles three segments, seeded:

1. **switch** (`switch_s`): a new heading and speed every `hold_s` (~0.1 s): many steps, so
   latency, lag and gain are all seen; headings aim about the point behind the cell (seen from
   the workspace centre), so the robot stays near it;
2. **free** (`free_s`): no field: robot and cell drift with the flow alone (the flow coupling);
3. **push** (`push_s`): the robot goes round the cell to its far side (seen from the workspace
   centre) and pushes it back toward the centre, aimed off its centre by up to `offset` of the
   contact distance, so that pushes slide as well as stick (mobility ratio, friction); pushing
   toward the centre keeps the cell off the walls.

It reads the tracked positions only once every `react_s` (0.5 s), at the frames where the
calibration's rollout windows start (every `calibration.stride` frames, 30 at 60 fps), and steers
by them until the next read. A command that answered the positions inside a window would answer
that window's Brownian motion, which a rollout replaying the command does not see: the feedback
then reads as the plant's (a steered push that corrects its slide looks like friction). Measured on
one plant (friction 0.065; the loss against the friction alone, every other value at its truth):
reading every frame, the minimum at 0.16-0.20 in each of five 5-minute recordings; reading every
0.5 s, at 0.06-0.12 in each of four.

It serves no task: run it with the task's failure turned off (`conf/controller/excitation.yaml`
says how) and record the run (`python -m micropush.record`).
"""

from __future__ import annotations

import math

import numpy as np

from micropush.control.base import Controller
from micropush.control.model import NominalModel
from micropush.task.pushing import TaskObservation


class ExcitationController(Controller):
    """Switching, free and pushing segments in turn (see the module).

    Args:
        model: the nominal model (its v_max, radii and dt).
        hold_s: how long each switching command is held (s).
        switch_s, free_s, push_s: the segments' lengths (s).
        speed_min, speed_max: the switching speeds, as fractions of v_max.
        spread_deg: the switching headings' spread about the direction to the point behind the cell (deg).
        push_speed: the push's speed, a fraction of v_max.
        offset: the push's aim off the cell centre, at most this fraction of the contact distance.
        react_s: how often it reads the tracked positions (s); between reads it steers by the last.
    """

    def __init__(self, model: NominalModel, *, hold_s: float, switch_s: float, free_s: float,
                 push_s: float, speed_min: float, speed_max: float, spread_deg: float,
                 push_speed: float, offset: float, react_s: float):
        super().__init__()
        self.model = model
        dt = float(model.dt)
        self.hold = max(1, round(hold_s / dt))
        self.lengths = {"switch": max(1, round(switch_s / dt)), "free": max(0, round(free_s / dt)),
                        "push": max(0, round(push_s / dt))}
        self.speed_min, self.speed_max = float(speed_min), float(speed_max)
        self.spread = math.radians(spread_deg)
        self.push_speed, self.offset = float(push_speed), float(offset)
        self.react = max(1, round(react_s / dt))
        self.rng = np.random.default_rng(0)

    def reset(self, rng: np.random.Generator) -> None:
        self.rng = rng
        self.segment, self.left, self.k = "free", 0, 0
        self.u = np.zeros(2)
        self.aim = 0.0
        self.t = 0  # steps since reset: the first reads the positions

    def _next_segment(self) -> None:
        order = ("switch", "free", "push")
        self.segment = order[(order.index(self.segment) + 1) % 3]
        self.left = self.lengths[self.segment]
        self.k = 0
        if self.segment == "push":
            self.aim = float(self.rng.uniform(-self.offset, self.offset))

    def act(self, obs: TaskObservation) -> np.ndarray:
        while self.left <= 0:
            self._next_segment()
        v_max, reach = float(self.model.v_max), self.model.contact_distance
        # step t sees the frame t - 1 (the state after the step before): reading at the steps after
        # each multiple of `react` frames reads the frames a calibration's windows start at
        if self.t == 0 or (self.t - 1) % self.react == 0:
            self.seen = (np.asarray(obs.p_r, dtype=float).copy(), np.asarray(obs.p_c, dtype=float).copy())
        self.t += 1
        p_r, p_c = self.seen
        # the push point: behind the cell as seen from the workspace centre, so pushes bring it back
        away = p_c / max(float(np.hypot(*p_c)), 1e-9) if np.hypot(*p_c) > 1e-9 else np.array((1.0, 0.0))
        if self.segment == "free":
            self.u = np.zeros(2)
        elif self.segment == "switch":
            if self.k % self.hold == 0:
                to = p_c + (reach + 6.0) * away - p_r
                heading = math.atan2(to[1], to[0]) + float(self.rng.uniform(-self.spread, self.spread))
                speed = v_max * float(self.rng.uniform(self.speed_min, self.speed_max))
                self.u = speed * np.array((math.cos(heading), math.sin(heading)))
        else:
            rel = p_r - p_c
            at = math.atan2(rel[1], rel[0])
            want = math.atan2(away[1], away[0])
            miss = math.remainder(want - at, 2 * math.pi)
            if abs(miss) > math.radians(35.0):
                # round the cell at a clearance, toward the push point
                step = at + math.copysign(math.radians(40.0), miss)
                target = p_c + (reach + 5.0) * np.array((math.cos(step), math.sin(step)))
            else:
                side = np.array((-away[1], away[0]))
                target = p_c + self.aim * reach * side
            d = target - p_r
            self.u = self.push_speed * v_max * d / max(float(np.hypot(*d)), 1e-9)
        self.k += 1
        self.left -= 1
        self.phase = self.segment
        self.nominal = self.u.copy()
        return self.u.copy()
