"""Curves, waypoint progression, CTE and the three termination kinds."""


import numpy as np
import pytest
from conftest import make_sim, make_task

from micropush.config import make
from micropush.task import curves
from micropush.task.pushing import FAILURE, SUCCESS, TRUNCATED
from micropush.task.waypoints import WaypointTracker


def test_circle_geometry():
    w = make("curve", "circle")
    assert w.shape == (140, 2)
    assert np.allclose(np.linalg.norm(w, axis=1), 90.0)
    assert np.allclose(w[0], [90.0, 0.0])
    assert w[1][1] > 0  # counter-clockwise


def test_clover_geometry():
    w = make("curve", "clover")
    assert w.shape == (140, 2)
    assert np.allclose(w[0], 0.0) and np.allclose(w[70], 0.0)  # both lemniscates start at the origin
    # the second half is the first rotated by 90 degrees
    assert np.allclose(w[70:], np.stack([-w[:70, 1], w[:70, 0]], axis=1))
    assert np.abs(w).max() == pytest.approx(50.0, abs=0.1)
    t = curves.tangents(w)
    # the lap turns 90 degrees at each junction (direction (1,1) into (-1,1) and back)
    assert np.degrees(np.arccos(np.clip(t[69] @ t[70], -1, 1))) == pytest.approx(90, abs=12)


def test_square_geometry():
    w = make("curve", "square")
    assert w.shape == (140, 2)
    assert np.allclose(w[0], [75.0, -75.0])
    for corner, i in (((75, 75), 35), ((-75, 75), 70), ((-75, -75), 105)):
        assert np.allclose(w[i], corner)
    assert np.allclose(np.abs(w).max(axis=0), 75.0)


@pytest.mark.parametrize("bad", [2, 0, -5])
def test_too_few_waypoints_rejected(bad):
    with pytest.raises(ValueError, match="n_waypoints"):
        make("curve", "circle", n_waypoints=bad)


def test_cte_sign_is_positive_left_of_travel():
    w = np.array([[0.0, 0.0], [10.0, 0.0], [10.0, 10.0]])
    tr = WaypointTracker(w, reach_radius=1.0)
    tr.reset(0)  # segment 0 -> 1 travels +x; left is +y
    assert tr.cross_track((3.0, 2.0)) == pytest.approx(2.0)
    assert tr.cross_track((3.0, -1.5)) == pytest.approx(-1.5)


def test_multiple_advances_in_one_step():
    w = np.array([[0.0, 0.0], [1.0, 0.0], [2.0, 0.0], [3.0, 0.0], [50.0, 0.0], [50.0, 50.0]])
    tr = WaypointTracker(w, reach_radius=2.0)
    tr.reset(0)
    assert tr.update((1.5, 0.0)) == 4  # waypoints 0, 1, 2, 3 are all within 2 px
    assert tr.index == 4 and tr.advances == 4
    assert tr.update((1.5, 0.0)) == 0


def test_advances_wrap_and_stop_at_target():
    w = make("curve", "circle", n_waypoints=8, radius=1.0)
    tr = WaypointTracker(w, reach_radius=5.0)
    tr.reset(3)
    assert tr.update((0.0, 0.0)) == 8 and tr.done
    assert tr.index == 3  # a full lap wraps around


def quiet_task(waypoints, **kw):
    sim = make_sim(flow=make("flow", "none"), diffusion_robot=0.0, diffusion_cell=0.0, position_noise=0.0)
    return make_task(sim, waypoints, **kw)


def test_evaluation_reset_is_deterministic_and_behind_the_cell():
    task = quiet_task(make("curve", "circle"))
    obs = task.reset(np.random.default_rng(0))
    assert np.allclose(task.plant.cell, [90.0, 0.0])
    assert task.tracker.index == 1 and obs.index == 1
    assert task.plant.gap == pytest.approx(2.0)
    behind = task.plant.cell - task.plant.robot
    assert behind @ task.tracker.tangents[0] == pytest.approx(19.0)
    task.reset(np.random.default_rng(99))
    assert np.allclose(task.plant.cell, [90.0, 0.0])


def test_training_reset_randomises_within_ranges():
    task = quiet_task(make("curve", "clover"), randomize=True)
    starts, gaps = set(), []
    for s in range(50):
        task.reset(np.random.default_rng(s))
        starts.add(task.tracker.index)
        gaps.append(task.plant.gap)
        c = task.waypoints.mean(axis=0)
        assert np.all(np.abs(c) <= 20.0 + 1e-9)
    assert len(starts) > 20
    assert min(gaps) > 0.0 and max(gaps) < 4.5


def test_termination_kinds_are_distinct():
    w = make("curve", "circle")
    task = quiet_task(w, max_steps=5)
    task.reset(np.random.default_rng(0))
    outcomes = [task.step(np.zeros(2)).outcome for _ in range(5)]
    assert outcomes == ["", "", "", "", TRUNCATED]
    with pytest.raises(RuntimeError):  # an ended episode cannot be continued
        task.step(np.zeros(2))

    task = quiet_task(w)
    task.reset(np.random.default_rng(0))
    task.plant.place(cell=(101.0, task.plant.cell_xy[1]))  # 11 px right of travel: the tangent at (90, 0) heads +y
    res = task.step(np.zeros(2))
    assert res.outcome == FAILURE and res.terminated and not res.truncated
    assert res.cte == pytest.approx(-11.0, abs=0.5)

    task = quiet_task(w, reach_radius=500.0)  # every waypoint reached at once
    task.reset(np.random.default_rng(0))
    res = task.step(np.zeros(2))
    assert res.outcome == SUCCESS and res.advances == 140


def test_training_plant_ranges_are_drawn_per_reset_from_the_episode_seed():

    ranges = {"flow_scale": [1.0, 2.5], "latency_steps": [0, 2], "gain_factor": [0.8, 1.0]}
    task = make_task(make_sim(flow=make("flow", "poiseuille")), make("curve", "clover"), randomize=True, plant_ranges=ranges)
    draws = []
    for seed in range(40):
        task.reset(np.random.default_rng(seed))
        draws.append(dict(task.drawn))
        assert task.plant.flow.scale == task.drawn["flow_scale"] and task.plant.latency_steps == task.drawn["latency_steps"]
    scales = [d["flow_scale"] for d in draws]
    assert 1.0 <= min(scales) < 1.3 and 2.2 < max(scales) <= 2.5
    assert {d["latency_steps"] for d in draws} == {0, 1, 2}
    task.reset(np.random.default_rng(7))
    assert task.drawn == draws[7]  # the same seed, the same plant
    # the draws take their own stream: the reset geometry and physics of a seed do not move
    plain = make_task(make_sim(flow=make("flow", "poiseuille")), make("curve", "clover"), randomize=True)
    a, b = plain.reset(np.random.default_rng(3)), task.reset(np.random.default_rng(3))
    assert np.array_equal(a.p_c, b.p_c) and np.array_equal(a.p_r, b.p_r)


def test_a_waypoint_is_reached_at_exactly_the_reach_radius_and_not_beyond():
    # model.md: reached when |p_c - w_i| <= r_wp. For a simulated cell the boundary has probability
    # zero, so `<` would change no episode; the rule is still the spec's, and a cell placed on it
    # is reached
    w = np.array([[0.0, 0.0], [20.0, 0.0], [40.0, 0.0], [60.0, 0.0]])
    tr = WaypointTracker(w, reach_radius=2.0)
    tr.reset(1)
    assert tr.update((22.0, 0.0)) == 1 and tr.index == 2  # exactly 2 px: reached
    tr.reset(1)
    assert tr.update((20.0, 2.0000001)) == 0 and tr.index == 1  # a hair outside: not
    tr.reset(1)
    assert tr.update((23.0, 0.0)) == 0 and tr.index == 1  # 1.5 r_wp: not reached
    assert tr.distance((23.0, 0.0)) == pytest.approx(3.0)


def test_a_cell_at_one_and_a_half_reach_radii_never_advances_the_task():
    task = quiet_task(make("curve", "circle"), max_steps=5)
    task.reset(np.random.default_rng(0))
    goal = task.tracker.goal
    start = task.tracker.index
    # hold the cell 1.5 r_wp from the active waypoint, radially outward (no flow, no noise: it stays)
    task.plant.reset(task.plant.robot_xy, goal * (1 + 1.5 * task.reach_radius / np.linalg.norm(goal)), np.random.default_rng(1))
    result = task.step(np.zeros(2))
    assert result.advances == 0 and task.tracker.index == start and task.tracker.advances == 0
