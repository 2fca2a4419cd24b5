"""The MPC: DPP, statuses, the speed cone, pushing, going round, the fast path, fallbacks."""

import numpy as np
import pytest

from micropush.control.mpc import MPCController, flow_aware_direction
from micropush.control.mpc_problem import PushProblem, Weights
from micropush.evaluate import run_episode
from micropush.seeding import episode_rngs
from micropush.sim.flow import NoFlow, PoiseuilleFlow
from micropush.sim.simulator import Simulator
from micropush.task import curves
from micropush.task.pushing import PushingTask


def line(n=100, spacing=4.0):
    return np.stack([np.arange(n) * spacing - 150.0, np.zeros(n)], axis=1)


def rollout(task, ctl, seed, steps):
    """Step an episode, recording what the controller saw and did."""
    task_rng, ctl_rng = episode_rngs(seed)
    obs = task.reset(task_rng)
    ctl.reset(ctl_rng)
    log = []
    for _ in range(steps):
        u = ctl.act(obs)
        log.append((obs, u.copy(), ctl.phase))
        if task.step(u).outcome:
            break
        obs = task.observe()
    return log


def test_problem_is_dpp():
    p = PushProblem(10, 1 / 60, 50.0, 0.2, 0.8, Weights())
    assert p.problem.is_dpp()


def test_typical_states_solve_optimally_within_the_cone():
    task = PushingTask(Simulator(flow=PoiseuilleFlow()), curves.clover())
    ctl = MPCController()
    log = rollout(task, ctl, seed=1, steps=600)
    assert ctl.solves == len(log) and ctl.fallbacks == 0
    speeds = [np.linalg.norm(u) for _, u, _ in log]
    assert max(speeds) <= 50.0 + 1e-6
    assert {"push"} <= {phase for _, _, phase in log}


def test_pushes_a_cell_along_a_straight_line():
    sim = Simulator(flow=NoFlow())
    task = PushingTask(sim, line())
    ctl = MPCController()
    log = rollout(task, ctl, seed=0, steps=240)  # 4 s
    assert sim.cell_xy[0] - (-150.0) > 100.0  # more than 25 px/s on average
    assert abs(sim.cell_xy[1]) < 2.0
    assert task.tracker.advances > 25
    assert np.mean([ph == "push" for _, _, ph in log]) > 0.8


def test_goes_round_a_cell_approached_from_the_wrong_side():
    sim = Simulator(flow=NoFlow(), diffusion_robot=0.0, diffusion_cell=0.0, position_noise=0.0)
    task = PushingTask(sim, line())
    ctl = MPCController()
    task_rng, ctl_rng = episode_rngs(0)
    task.reset(task_rng)
    ctl.reset(ctl_rng)
    # the robot starts in front of the cell, between it and its goal
    cx, cy = sim.cell_xy
    sim.place(robot=(cx + 19.0, cy + 0.5))
    sim.measure(first=True)
    obs = task.observe()
    start = sim.cell
    phases = []
    for _ in range(300):
        u = ctl.act(obs)
        phases.append(ctl.phase)
        task.step(u)
        obs = task.observe()
        assert sim.cell_xy[0] >= start[0] - 0.5, "pushed the cell away from its goal"
        if task.tracker.advances >= 3:
            break
    assert phases[0] == "around"
    assert task.tracker.advances >= 3


@pytest.mark.parametrize("flow_model", ["none", "measured"])
def test_fast_path_matches_cvxpy_on_episode_states(flow_model):
    task = PushingTask(Simulator(flow=PoiseuilleFlow()), curves.square())
    # tight tolerances: both paths then sit on the optimum, not on two nearby stopping iterates
    ctl = MPCController(flow_model=flow_model, solver_tol=1e-10)
    log = rollout(task, ctl, seed=2, steps=400)
    checked = 0
    for obs, _, _ in log[::10]:
        _, values = ctl.parameters(obs)
        fast_status, fast_u = ctl.fast.solve(values)
        ctl.problem.set(values)
        status, ref_u = ctl.problem.solve(**ctl.solver_opts)
        assert fast_status == "Solved" and status == "optimal"
        assert np.abs(fast_u[0] - ref_u[0]).max() <= 1e-5  # px/s: the command the controller applies
        assert np.abs(fast_u - ref_u).max() <= 1e-3  # the plan's tail is weakly determined (flat cost)
        checked += 1
    assert checked >= 30


def test_solver_failures_fall_back_to_shifted_plan_then_pid():
    task = PushingTask(Simulator(flow=NoFlow()), curves.circle(), max_steps=300)
    ctl = MPCController()
    task_rng, ctl_rng = episode_rngs(0)
    obs = task.reset(task_rng)
    ctl.reset(ctl_rng)
    for _ in range(30):
        task.step(ctl.act(obs))
        obs = task.observe()
    plan = ctl.plan.copy()
    # a real failure: Clarabel stops at its iteration limit before converging
    ctl.fast.set_settings(max_iter=1)
    outs = []
    for k in range(ctl.H + 5):
        outs.append(ctl.act(obs))
        res = task.step(outs[-1])
        obs = task.observe()
        if res.outcome:
            break
    assert np.allclose(outs[0], plan[1]) and np.allclose(outs[ctl.H - 2], plan[ctl.H - 1])
    assert ctl.fallbacks == len(outs)
    assert ctl.fallbacks_pid == len(outs) - (ctl.H - 1)


def test_episode_completes_and_counts_fallbacks_when_every_solve_fails():
    task = PushingTask(Simulator(flow=NoFlow()), curves.circle(), max_steps=400)
    ctl = MPCController(solver_max_iter=1)
    row, _ = run_episode(task, ctl, seed=0, trace=False)
    assert row["outcome"] in ("success", "failure", "truncated")
    assert row["fallbacks"] == row["steps"] == row["fallbacks_pid"]
    assert row["progress"] > 0.2  # the PID law carried on


def test_flow_aware_direction_cancels_the_drift():
    to_goal, drift = np.array([0.0, 10.0]), np.array([8.0, 0.0])
    d = flow_aware_direction(to_goal, drift, 40.0)
    v = 40.0 * d + drift
    assert abs(v[0]) < 1e-9 and v[1] > 0
    assert np.allclose(flow_aware_direction(to_goal, np.zeros(2), 40.0), [0.0, 1.0])


@pytest.mark.parametrize("curve", ["circle", "clover", "square"])
def test_mpc_succeeds_without_flow_quick(curve):
    task = PushingTask(Simulator(flow=NoFlow()), getattr(curves, curve)())
    ctl = MPCController()
    rows = [run_episode(task, ctl, seed=s, trace=False)[0] for s in range(3)]
    assert all(r["outcome"] == "success" for r in rows), [r["outcome"] for r in rows]


@pytest.mark.slow
@pytest.mark.parametrize("curve", ["circle", "clover", "square"])
def test_mpc_competence_without_flow(curve):
    task = PushingTask(Simulator(flow=NoFlow()), getattr(curves, curve)())
    ctl = MPCController()
    outcomes = [run_episode(task, ctl, seed=s, trace=False)[0]["outcome"] for s in range(20)]
    assert outcomes.count("success") >= 19, outcomes
