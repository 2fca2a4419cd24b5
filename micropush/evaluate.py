"""Rollouts of a controller over seeded episodes: episode rows and per-step traces.

An episode depends only on its seed: its SeedSequence is split into the task's stream (reset
draws, flow, Brownian motion, sensing) and the controller's stream, and the task and controller
are fully reset. So episodes can run in any order or process and give identical numbers.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import ProcessPoolExecutor
from typing import Protocol

import numpy as np

from micropush.control.base import Controller
from micropush.seeding import episode_rngs
from micropush.task.metrics import EpisodeMetrics
from micropush.task.pushing import PushingTask, StepResult

TRACE_COLUMNS = (
    "step", "t", "robot_x", "robot_y", "cell_x", "cell_y", "waypoint", "goal_x", "goal_y",
    "cte", "contact", "u_x", "u_y", "u_nom_x", "u_nom_y", "flow_speed", "phase",
)


class Meter(Protocol):
    """An extra per-episode account (e.g. the training return): `start` after the reset, `add`
    after each step, `summary` the columns it adds to the row."""

    def start(self, task: PushingTask, controller: Controller) -> None: ...
    def add(self, result: StepResult, task: PushingTask, controller: Controller) -> None: ...
    def summary(self) -> dict: ...


def run_episode(task: PushingTask, controller: Controller, seed: int, trace: bool = True,
                meters: Sequence[Meter] = ()) -> tuple[dict, dict | None]:
    """Roll out one episode; returns (metrics row, trace columns or None)."""
    task_rng, controller_rng = episode_rngs(seed)
    obs = task.reset(task_rng)
    controller.reset(controller_rng)
    sim = task.sim
    metrics = EpisodeMetrics(sim.dt, task.tracker.target)
    for m in meters:
        m.start(task, controller)
    rec: dict[str, list] = {k: [] for k in TRACE_COLUMNS} if trace else {}
    while True:
        flow_speed = sim.flow.speed  # the speed acting during this step
        u = controller.act(obs)
        result = task.step(u)
        applied = sim.u_applied
        contact = sim.in_contact
        metrics.add(applied, result.cte, contact)
        for m in meters:
            m.add(result, task, controller)
        if trace:
            goal = task.tracker.goal
            nominal = controller.nominal
            for key, value in zip(
                TRACE_COLUMNS,
                (sim.steps, sim.t, *sim.robot_xy, *sim.cell_xy, task.tracker.index, goal[0], goal[1],
                 result.cte, int(contact), applied[0], applied[1], nominal[0], nominal[1], flow_speed,
                 controller.phase),
            ):
                rec[key].append(value)
        if result.outcome:
            break
        obs = task.observe()
    row = {"seed": seed, **metrics.summary(result.outcome, task.tracker.advances), **controller.episode_stats()}
    for m in meters:
        row.update(m.summary())
    if trace:
        rec = {k: np.asarray(v) for k, v in rec.items()}
        rec["seed"] = np.full(len(rec["step"]), seed)
    return row, (rec if trace else None)


_worker: tuple[PushingTask, Controller] | None = None


def _init_worker(make: Callable[[], tuple[PushingTask, Controller]]) -> None:
    global _worker
    _worker = make()


def _run_in_worker(seed: int, trace: bool) -> tuple[dict, dict | None]:
    return run_episode(*_worker, seed=seed, trace=trace)


def iter_episodes(
    make: Callable[[], tuple[PushingTask, Controller]],
    seeds: Sequence[int],
    workers: int = 1,
    trace: bool = True,
) -> Iterator[tuple[dict, dict | None]]:
    """Yield (row, trace) per seed, in seed order; `make` builds a task and a controller.

    With workers > 1 each process builds its own pair once (MPC problems are built once, then
    stepped) and runs whole episodes; `make` must be picklable.
    """
    if workers <= 1:
        task, controller = make()
        for seed in seeds:
            yield run_episode(task, controller, seed, trace)
        return
    with ProcessPoolExecutor(max_workers=workers, initializer=_init_worker, initargs=(make,)) as pool:
        yield from pool.map(_run_in_worker, seeds, [trace] * len(seeds))
