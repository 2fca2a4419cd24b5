"""Rollouts of a controller over seeded episodes: episode rows and per-step traces.

An episode depends only on its seed: its SeedSequence is split into the task's stream (reset
draws, flow, Brownian motion, sensing) and the controller's stream, and the task and controller
are fully reset. So episodes can run in any order or process and give identical numbers.
"""

from __future__ import annotations

import signal
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import ProcessPoolExecutor
from typing import Protocol

import numpy as np

from micropush.control.base import Controller
from micropush.seeding import episode_rngs
from micropush.task.metrics import EpisodeMetrics
from micropush.task.pushing import INVALID, PushingTask, StepResult

TRACE_COLUMNS = (
    "step", "t", "robot_x", "robot_y", "cell_x", "cell_y", "waypoint", "goal_x", "goal_y",
    "cte", "contact", "u_x", "u_y", "u_nom_x", "u_nom_y", "flow_speed", "phase",
    "cell_drift_x", "cell_drift_y", "action_x", "action_y",
    # what the controller sees after the step (the same instant as robot_x ...: tracking error is a
    # difference of columns), and whether each object was detected in that measurement
    "seen_robot_x", "seen_robot_y", "seen_cell_x", "seen_cell_y", "robot_ok", "cell_ok",
    # the command sent this step (enveloped, before the latency): what a rig records
    "sent_x", "sent_y",
    # 1 on an invalid episode's last step (a command or state that is not finite; the episode's
    # row names which): its positions are not a state to record
    "invalid",
)


class Meter(Protocol):
    """An extra per-episode account (e.g. the training return): `start` after the reset, `add`
    after each step, `summary` the columns it adds to the row."""

    def start(self, task: PushingTask, controller: Controller) -> None: ...
    def add(self, result: StepResult, task: PushingTask, controller: Controller) -> None: ...
    def summary(self) -> dict: ...


class Episode:
    """One seeded episode stepped explicitly (what `run_episode` runs to the end; a viewer steps
    it frame by frame). After each `step`, `trace` holds the steps so far if recording."""

    def __init__(self, task: PushingTask, controller: Controller, seed: int, trace: bool = True,
                 meters: Sequence[Meter] = ()):
        self.task, self.controller, self.seed, self.meters = task, controller, int(seed), list(meters)
        task_rng, controller_rng = episode_rngs(seed)
        self.obs = task.reset(task_rng)
        controller.reset(controller_rng)
        self.metrics = EpisodeMetrics(task.plant.dt, task.tracker.target)
        for m in self.meters:
            m.start(task, controller)
        self.trace: dict[str, list] | None = {k: [] for k in TRACE_COLUMNS} if trace else None
        self.result: StepResult | None = None

    @property
    def done(self) -> bool:
        return self.result is not None and bool(self.result.outcome)

    def step(self) -> StepResult:
        task, controller, plant = self.task, self.controller, self.task.plant
        before = task.state  # the truth as the step starts: the flow acting, its drag on the cell
        u = controller.act(self.obs)
        result = self.result = task.step(u)
        applied = plant.u_applied
        after = task.state
        seen = self.obs = task.observe()  # the next step's view (the terminal one too)
        contact = after.contact if after is not None else False
        self.metrics.add(applied, result.cte, contact)
        for m in self.meters:
            m.add(result, task, controller)
        if self.trace is not None:
            goal = task.tracker.goal
            nominal = controller.nominal
            invalid = result.outcome == INVALID
            # a command that is not finite is never sent: the plant did not step, and the row is the
            # step it would have been (its step number and time one on), not a copy of the last one
            unsent = invalid and task.invalid == "command"
            step_no, t = (plant.steps + 1, plant.t + plant.dt) if unsent else (plant.steps, plant.t)
            for key, value in zip(
                TRACE_COLUMNS,
                (step_no, t, *after.robot, *after.cell, task.tracker.index, goal[0], goal[1],
                 result.cte, int(contact), applied[0], applied[1], nominal[0], nominal[1], before.flow_speed,
                 controller.phase, before.cell_drift[0], before.cell_drift[1], controller.action[0],
                 controller.action[1], seen.p_r[0], seen.p_r[1], seen.p_c[0], seen.p_c[1], int(seen.robot_ok),
                 int(seen.cell_ok), plant.u_sent[0], plant.u_sent[1], int(invalid)),
            ):
                self.trace[key].append(value)
        return result

    def row(self) -> dict:
        """The episode's row of episodes.csv (once it is done)."""
        row = {"seed": self.seed, **self.metrics.summary(self.result.outcome, self.task.tracker.advances),
               **self.controller.episode_stats(), **self.task.plant.episode_stats()}
        if self.result.outcome == INVALID:  # which quantity was not finite; `steps` says when
            row["invalid"] = self.task.invalid
        for m in self.meters:
            row.update(m.summary())
        return row

    def trace_columns(self) -> dict:
        rec = {k: np.asarray(v) for k, v in self.trace.items()}
        rec["seed"] = np.full(len(rec["step"]), self.seed)
        return rec


def run_episode(task: PushingTask, controller: Controller, seed: int, trace: bool = True,
                meters: Sequence[Meter] = (), frames_dir: str | None = None) -> tuple[dict, dict | None]:
    """Roll out one episode; returns (metrics row, trace columns or None). `frames_dir`: where a
    camera that keeps its frames (sensing.save_frames) writes them, one folder per seed."""
    episode = Episode(task, controller, seed, trace, meters)
    while not episode.done:
        episode.step()
    frames = getattr(getattr(task.plant, "sensing", None), "frames", None)
    if frames_dir is not None and frames:
        from micropush.sensing.frames import write_frames

        write_frames(frames, f"{frames_dir}/seed_{seed:04d}")
    return episode.row(), (episode.trace_columns() if trace else None)


_worker: tuple[PushingTask, Controller] | None = None


def _init_worker(make: Callable[[], tuple[PushingTask, Controller]]) -> None:
    global _worker
    # Ctrl-C reaches the whole process group: the parent handles it (and keeps what is finished)
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    _worker = make()


def _run_in_worker(seed: int, trace: bool, frames_dir: str | None) -> tuple[dict, dict | None]:
    return run_episode(*_worker, seed=seed, trace=trace, frames_dir=frames_dir)


def iter_episodes(
    make: Callable[[], tuple[PushingTask, Controller]],
    seeds: Sequence[int],
    workers: int = 1,
    trace: bool = True,
    frames_dir: str | None = None,
) -> Iterator[tuple[dict, dict | None]]:
    """Yield (row, trace) per seed, in seed order; `make` builds a task and a controller.

    With workers > 1 each process builds its own pair once (MPC problems are built once, then
    stepped) and runs whole episodes; `make` must be picklable.
    """
    if workers <= 1:
        task, controller = make()
        for seed in seeds:
            yield run_episode(task, controller, seed, trace, frames_dir=frames_dir)
        return
    pool = ProcessPoolExecutor(max_workers=workers, initializer=_init_worker, initargs=(make,))
    try:
        yield from pool.map(_run_in_worker, seeds, [trace] * len(seeds), [frames_dir] * len(seeds))
    finally:
        # an interrupted caller (Ctrl-C, SIGTERM) waits for the running episodes only
        pool.shutdown(wait=True, cancel_futures=True)
