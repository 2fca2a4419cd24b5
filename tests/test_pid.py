"""PID controller: contact regimes, going round the cell, competence without flow."""

import numpy as np
import pytest
from conftest import make_controller, make_sim, make_task

from micropush.config import make
from micropush.rollout import run_episode


def episode_setup(curve="clover", flow=None, **task_kw):
    sim = make_sim(flow=flow or "none")
    return make_task(sim, make("curve", curve), **task_kw), make_controller("pid")


def test_pushing_reaches_touch_with_both_stick_and_slip():
    task, pid = episode_setup("clover")
    row, _ = run_episode(task, pid, seed=0, trace=False)
    sim = task.plant
    assert row["outcome"] == "success"
    assert sim.n_touch > 1000
    # both regimes matter: stick while pushing straight, slip while re-aligning round the cell
    assert sim.n_stick > 0.2 * sim.n_touch
    assert sim.n_slip > 0.02 * sim.n_touch
    assert row["contact_fraction"] > 0.5


def test_goes_round_a_cell_that_slid_past_its_waypoint():
    line = np.stack([np.arange(0.0, 400.0, 4.0) - 150.0, np.zeros(100)], axis=1)
    sim = make_sim(flow=make("flow", "none"), diffusion_robot=0.0, diffusion_cell=0.0, position_noise=0.0)
    task = make_task(sim, line)
    pid = make_controller("pid")
    obs = task.reset(np.random.default_rng(0))
    pid.reset(np.random.default_rng(0))
    # the cell has slid 6 px past waypoint 1 and 3 px to the side: the goal is behind it
    task.plant.place(cell=(line[1, 0] + 6.0, 3.0))
    task.plant.measure(first=True)
    obs = task.observe()
    start = task.plant.cell
    phases, moved_while_around = [], 0.0
    for _ in range(600):
        u = pid.act(obs)
        task.step(u)
        phases.append(pid.phase)
        if pid.phase == "around":
            moved_while_around = max(moved_while_around, np.linalg.norm(task.plant.cell - start))
        obs = task.observe()
        if task.tracker.advances >= 1:
            break
    assert "around" in phases  # it went round instead of pushing the cell further away
    assert moved_while_around < 2.0
    assert task.tracker.advances >= 1, "the cell was never brought back to its waypoint"


@pytest.mark.parametrize("curve", ["circle", "clover", "square"])
def test_competence_without_flow(curve):
    task, pid = episode_setup(curve)
    outcomes = [run_episode(task, pid, seed=s, trace=False)[0]["outcome"] for s in range(20)]
    assert outcomes.count("success") >= 19, outcomes
