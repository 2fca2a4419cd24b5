"""The MPC: DPP, statuses, the speed cone, pushing, going round, the fast path, fallbacks."""

import math

import numpy as np
import pytest
from conftest import make_controller, make_sim, make_task

from micropush.config import make
from micropush.control.geometry import alignment_gate
from micropush.control.mpc import MPCController, flow_aware_direction
from micropush.control.mpc_problem import PushProblem, Weights
from micropush.rollout import run_episode
from micropush.seeding import episode_rngs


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
    task = make_task(make_sim(flow=make("flow", "poiseuille")), make("curve", "clover"))
    ctl = make_controller("mpc")
    log = rollout(task, ctl, seed=1, steps=600)
    assert ctl.solves == len(log) and ctl.fallbacks == 0
    speeds = [np.linalg.norm(u) for _, u, _ in log]
    assert max(speeds) <= 50.0 + 1e-6
    assert {"push"} <= {phase for _, _, phase in log}


def test_pushes_a_cell_along_a_straight_line():
    sim = make_sim(flow=make("flow", "none"))
    task = make_task(sim, line())
    ctl = make_controller("mpc")
    log = rollout(task, ctl, seed=0, steps=240)  # 4 s
    assert sim.cell_xy[0] - (-150.0) > 100.0  # more than 25 px/s on average
    assert abs(sim.cell_xy[1]) < 2.0
    assert task.tracker.advances > 25
    assert np.mean([ph == "push" for _, _, ph in log]) > 0.8


def test_goes_round_a_cell_approached_from_the_wrong_side():
    sim = make_sim(flow=make("flow", "none"), diffusion_robot=0.0, diffusion_cell=0.0, position_noise=0.0)
    task = make_task(sim, line())
    ctl = make_controller("mpc")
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


def episode_parameters(flow_model: str, every: int = 10) -> tuple[MPCController, list]:
    """The MPC's problem parameters at every `every`-th state of a square episode (all phases)."""
    task = make_task(make_sim(flow=make("flow", "poiseuille")), make("curve", "square"))
    ctl = make_controller("mpc", flow_model=flow_model)
    log = rollout(task, ctl, seed=2, steps=400)
    return ctl, [ctl.parameters(obs) for obs, _, _ in log[::every]]


@pytest.mark.parametrize("flow_model", ["none", "measured"])
def test_condensed_problem_is_the_cvxpy_problem(flow_model):
    """The fast path's P, q, A, b define cvxpy's objective (up to its constant) and constraints."""
    ctl, states = episode_parameters(flow_model)
    problem, H = ctl.problem, ctl.H
    rng = np.random.default_rng(0)
    assert {phase for phase, _ in states} == {"around", "approach", "push"}
    for _, values in states:
        P, q, A, b = ctl.fast.data(values)
        problem.set(values)
        n, m, bound = (problem.params[k].value for k in ("n", "m", "b"))

        def cvxpy_cost(u):
            problem.u.value, problem.s.value = u, u @ n
            return problem.problem.objective.value

        u1, u2 = rng.normal(0.0, 30.0, (2, H, 2))
        ours = [0.5 * u.ravel() @ P @ u.ravel() + q @ u.ravel() for u in (u1, u2)]
        theirs = [cvxpy_cost(u) for u in (u1, u2)]
        assert abs((ours[0] - ours[1]) - (theirs[0] - theirs[1])) <= 1e-9 * (1.0 + abs(theirs[0] - theirs[1]))
        slack = b - A @ u1.ravel()
        assert np.allclose(slack[:H], u1 @ n, atol=1e-12)                                  # n.u_t >= 0
        assert np.allclose(slack[H:2 * H], np.cumsum(u1, axis=0) * ctl.model_dt @ m - bound, atol=1e-12)
        cone = slack[2 * H:].reshape(H, 3)
        assert np.allclose(cone[:, 0], ctl.v_max) and np.allclose(cone[:, 1:], u1)      # |u_t| <= v_max


@pytest.mark.parametrize("flow_model", ["none", "measured"])
def test_the_solve_frame_is_the_same_problem_turned(flow_model):
    """The data the solve hands Clarabel (`frame_data`: rotated so that P and A stay fixed within a
    phase) is the world-frame problem turned: equal objectives and constraint slacks at x' = R'x."""
    ctl, states = episode_parameters(flow_model)
    rng = np.random.default_rng(1)
    for _, values in states:
        P, q, A, b = ctl.fast.data(values)
        (cs, sn), Pf, qf, Af, bf = ctl.fast.frame_data(values)
        u = rng.normal(0.0, 30.0, (ctl.H, 2))
        x, xf = u.ravel(), np.column_stack((cs * u[:, 0] + sn * u[:, 1], cs * u[:, 1] - sn * u[:, 0])).ravel()
        world, turned = 0.5 * x @ P @ x + q @ x, 0.5 * xf @ Pf @ xf + qf @ xf
        assert abs(world - turned) <= 1e-9 * (1.0 + abs(world))
        slack, slack_f = b - A @ x, bf - Af @ xf
        H = ctl.H
        assert np.allclose(slack[:2 * H], slack_f[:2 * H], atol=1e-9)
        cone, cone_f = slack[2 * H:].reshape(H, 3), slack_f[2 * H:].reshape(H, 3)
        assert np.allclose(cone[:, 0], cone_f[:, 0]) and np.allclose(np.hypot(*cone[:, 1:].T), np.hypot(*cone_f[:, 1:].T))
    # P and A depend on the phase alone in that frame
    by_phase = {}
    for phase, values in states:
        _, Pf, _, Af, _ = ctl.fast.frame_data(values)
        P0, A0 = by_phase.setdefault(phase, (Pf, Af))
        assert np.allclose(Pf, P0, atol=1e-12) and np.allclose(Af, A0, atol=1e-12)


@pytest.mark.filterwarnings("ignore:Solution may be inaccurate")  # the states skipped below
@pytest.mark.parametrize("flow_model", ["none", "measured"])
def test_fast_path_and_cvxpy_reach_the_same_optimum(flow_model):
    """Both paths, solved tightly and each polished to a certified KKT point, give one optimum;
    the fast path at its working tolerance is within 1e-2 px/s of it. (The solvers' own answers
    differ from it by up to ~1e-3 px/s at 1e-9: the cost is flat along the plan's tail. At 1e-9
    either one stops at AlmostSolved on about one state in 700, in a different one: skipped.)"""
    ctl, states = episode_parameters(flow_model)
    tight = make_controller("mpc", flow_model=flow_model, solver_tol=1e-9)
    checked = 0
    for _, values in states:
        assert ctl.fast.solve(values)[0] == "Solved"
        fast_status, fast_u = tight.fast.solve(values)
        tight.problem.set(values)
        status, ref_u = tight.problem.solve(**tight.solver_opts)
        if fast_status != "Solved" or status != "optimal":
            continue
        exact_fast, exact_ref = tight.fast.kkt_solution(values, fast_u), tight.fast.kkt_solution(values, ref_u)
        if exact_fast is None or exact_ref is None:
            continue
        assert np.abs(exact_fast - exact_ref).max() <= 1e-6  # px/s
        assert np.abs(fast_u - exact_fast).max() <= 3e-3 and np.abs(ref_u - exact_ref).max() <= 3e-3
        _, working = ctl.fast.solve(values)
        assert np.abs(working - exact_fast).max() <= 1e-2
        checked += 1
    assert checked >= 30


def test_solver_failures_fall_back_to_shifted_plan_then_pid():
    task = make_task(make_sim(flow=make("flow", "none")), make("curve", "circle"), max_steps=300)
    ctl = make_controller("mpc")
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
    task = make_task(make_sim(flow=make("flow", "none")), make("curve", "circle"), max_steps=400)
    ctl = make_controller("mpc", solver_max_iter=1)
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
    task = make_task(make_sim(flow=make("flow", "none")), make("curve", curve))
    ctl = make_controller("mpc")
    rows = [run_episode(task, ctl, seed=s, trace=False)[0] for s in range(3)]
    assert all(r["outcome"] == "success" for r in rows), [r["outcome"] for r in rows]


@pytest.mark.slow
@pytest.mark.parametrize("curve", ["circle", "clover", "square"])
def test_mpc_competence_without_flow(curve):
    task = make_task(make_sim(flow=make("flow", "none")), make("curve", curve))
    ctl = make_controller("mpc")
    outcomes = [run_episode(task, ctl, seed=s, trace=False)[0]["outcome"] for s in range(20)]
    assert outcomes.count("success") >= 19, outcomes


@pytest.mark.parametrize("curve", ["clover", "square"])
def test_push_direction_and_reference_follow_the_path(curve):
    """In every push state (not bringing the cell back): d points at the path point aim_distance
    ahead, and the cell's reference r_k lies k steps of v_ref * gate * dt along the path, the
    general polyline walk, whatever shortcut `parameters` takes when the waypoint is far enough."""
    task = make_task(make_sim(flow=make("flow", "poiseuille")), make("curve", curve))
    ctl = make_controller("mpc")
    log = rollout(task, ctl, seed=1, steps=1500)
    checked = near = 0
    for obs, _, _ in log:
        phase, values = ctl.parameters(obs)
        back = (obs.goal - obs.p_c) @ (obs.lookahead(1) - obs.goal) < 0.0
        if phase != "push" or back:
            continue
        path = ctl.path(obs)
        d = -np.asarray(values.o) / ctl.R
        aim = np.asarray(MPCController.path_point(path, ctl.aim_distance)) - obs.p_c
        assert np.allclose(d, aim / np.linalg.norm(aim), atol=1e-9)
        angle = math.acos(np.clip(np.asarray(values.n) @ d, -1.0, 1.0))
        step = ctl.v_ref * alignment_gate(angle, ctl.gate) * ctl.model_dt
        want = MPCController.path_point(path, [step * k for k in range(1, ctl.H + 1)])
        assert np.allclose(values.r, want, atol=1e-9)
        checked += 1
        near += np.linalg.norm(obs.goal - obs.p_c) < ctl.aim_distance
    assert checked >= 300 and near >= 20  # the waypoint nearer than the aim point: the walk is read


def test_turned_plan_reads_as_its_array():
    """The fast path's plan, turned back row by row as read, equals the whole plan turned at once."""
    ctl, states = episode_parameters("none")
    _, values = states[len(states) // 2]
    _, plan = ctl.fast.solve(values)
    whole = np.asarray(plan)
    assert whole.shape == (ctl.H, 2) and len(plan) == ctl.H
    for t in range(-ctl.H, ctl.H):
        assert np.allclose(plan[t], whole[t], atol=1e-12, rtol=0.0)
    assert np.allclose(plan.copy(), whole) and np.allclose(plan[1:3], whole[1:3])
    with pytest.raises(IndexError, match="out of range"):
        plan[ctl.H]
    # the same optimum as a tight world-frame solve: the turn back is the right way round
    tight = make_controller("mpc", solver_tol=1e-9)
    tight.problem.set(values)
    _, ref_u = tight.problem.solve(**tight.solver_opts)
    assert np.abs(whole - ref_u).max() <= 1e-2


def test_path_point_walk_equals_linear_interpolation():
    rng = np.random.default_rng(0)
    pts = np.cumsum(rng.normal(0.0, 5.0, (7, 2)), axis=0)
    cum = np.concatenate(([0.0], np.cumsum(np.hypot(*np.diff(pts, axis=0).T))))
    for s in [0.0, cum[-1], cum[-1] + 3.0, *rng.uniform(0.0, cum[-1], 50)]:
        want = [np.interp(min(s, cum[-1]), cum, pts[:, k]) for k in (0, 1)]
        assert np.allclose(MPCController.path_point((pts, cum), s), want, atol=1e-12)
    many = rng.uniform(0.0, cum[-1] + 5.0, 6)
    assert np.allclose(MPCController.path_point((pts, cum), many),
                       [[np.interp(min(x, cum[-1]), cum, pts[:, k]) for k in (0, 1)] for x in many], atol=1e-12)
