"""Physics invariants of the simulator (model.md sections 2-3)."""

import math

import numpy as np
import pytest
from conftest import make_sim

from micropush.config import make
from micropush.sim.actuation import envelope
from tests.conftest import place


def test_envelope_clips_norm_and_keeps_direction():
    u = envelope(np.array([300.0, -400.0]), 50.0, 1e-6)
    assert np.linalg.norm(u) == pytest.approx(50.0, abs=1e-5)
    assert u[0] / u[1] == pytest.approx(300.0 / -400.0)
    small = np.array([3.0, 4.0])
    assert np.allclose(envelope(small, 50.0, 1e-6), small, atol=1e-6)


def test_no_command_no_noise_no_motion(quiet_sim):
    place(quiet_sim, (-30.0, 5.0), (0.0, 0.0))
    for _ in range(300):
        quiet_sim.step(np.zeros(2))
    assert np.array_equal(quiet_sim.robot, [-30.0, 5.0])
    assert np.array_equal(quiet_sim.cell, [0.0, 0.0])


def test_head_on_push_moves_cell_at_w_c_of_free_speed(quiet_sim):
    place(quiet_sim, (-17.5, 0.0), (0.0, 0.0))
    for _ in range(60):  # 1 s: the lag has settled and touch is established
        quiet_sim.step(np.array([50.0, 0.0]))
    x0, r0 = quiet_sim.cell_xy[0], quiet_sim.robot_xy[0]
    quiet_sim.step(np.array([50.0, 0.0]))
    cell_speed = (quiet_sim.cell_xy[0] - x0) / quiet_sim.dt
    robot_speed = (quiet_sim.robot_xy[0] - r0) / quiet_sim.dt
    assert quiet_sim.w_c == pytest.approx(0.8)
    assert cell_speed == pytest.approx(0.8 * 50.0, rel=1e-6)
    assert robot_speed == pytest.approx(cell_speed, rel=1e-6)
    assert 0.0 <= quiet_sim.gap <= quiet_sim.h_touch


def test_actuation_lag_is_first_order(quiet_sim):
    place(quiet_sim, (0.0, 0.0), (100.0, 100.0))
    quiet_sim.step(np.array([0.0, 50.0]))
    tau, t = quiet_sim.tau_act, quiet_sim.dt
    # end-of-step speed of a first-order lag after one step
    assert quiet_sim.vry == pytest.approx(50.0 * (1 - math.exp(-t / tau)), rel=1e-6)
    for _ in range(30):
        quiet_sim.step(np.array([0.0, 50.0]))
    assert quiet_sim.vry == pytest.approx(50.0, rel=1e-3)


def test_near_field_moves_cell_before_touch(quiet_sim):
    place(quiet_sim, (-19.5, 0.0), (0.0, 0.0))  # gap 2.5 px, inside h_nf = 3
    quiet_sim.step(np.array([20.0, 0.0]))
    assert quiet_sim.gap > quiet_sim.h_touch
    assert quiet_sim.n_touch == 0
    assert quiet_sim.cell_xy[0] > 0.0


PENETRATION_TOL = 1e-6  # px, in the open workspace; a body wedged between a wall and the other may overlap more


def test_no_penetration_under_flow_and_noise():
    sim = make_sim(flow=make("flow", "poiseuille"))
    rng = np.random.default_rng(0)
    worst, touches = np.inf, 0
    for episode in range(25):  # 2 s pushes from the centre, so no wall is reached
        place(sim, (-19.0, 0.0), (0.0, 0.0), seed=episode)
        for k in range(120):
            d = sim.cell - sim.robot
            sim.step(50.0 * d / np.linalg.norm(d) + rng.normal(0, 20, 2))
            worst = min(worst, sim.gap)
        touches += sim.n_touch
    assert touches > 5000
    assert worst >= -PENETRATION_TOL


def test_wedged_at_a_wall_overlap_stays_small():
    sim = make_sim(flow=make("flow", "poiseuille"))
    place(sim, (150.0, 0.0), (170.0, 0.0))
    worst = np.inf
    for k in range(600):
        d = sim.cell - sim.robot
        sim.step(50.0 * d / np.linalg.norm(d) + np.array([0.0, 5.0]))
        worst = min(worst, sim.gap)
    assert worst >= -0.1


@pytest.mark.parametrize("lateral, regime", [(5.0, "stick"), (40.0, "slip")])
def test_stick_and_slip_regimes(quiet_sim, lateral, regime):
    place(quiet_sim, (-17.2, 0.0), (0.0, 0.0))
    for _ in range(30):  # establish a head-on touch
        quiet_sim.step(np.array([40.0, 0.0]))
    quiet_sim.n_stick = quiet_sim.n_slip = 0
    r0, c0 = quiet_sim.robot, quiet_sim.cell
    quiet_sim.step(np.array([40.0, lateral]))
    dr, dc = quiet_sim.robot - r0, quiet_sim.cell - c0
    if regime == "stick":
        # |v_t| <= mu_s v_n: no relative sliding, the pair moves as one
        assert quiet_sim.n_stick > 0 and quiet_sim.n_slip == 0
        assert np.allclose(dr, dc, atol=1e-3)
    else:
        assert quiet_sim.n_slip > 0
        assert dr[1] > dc[1] > 0.0  # the robot slides sideways and kinetic friction drags the cell


def test_walls_keep_bodies_inside():
    sim = make_sim(flow=make("flow", "none"))
    place(sim, (150.0, 150.0), (0.0, -150.0))
    for _ in range(400):
        sim.step(np.array([50.0, 50.0]))
    lim = sim.half_extent - sim.a_r
    assert sim.robot_xy[0] == pytest.approx(lim) and sim.robot_xy[1] == pytest.approx(lim)
    assert abs(sim.cell_xy[0]) <= sim.half_extent - sim.a_c and abs(sim.cell_xy[1]) <= sim.half_extent - sim.a_c


def test_brownian_mean_square_displacement():
    sim = make_sim(flow=make("flow", "none"), position_noise=0.0)
    rng = np.random.default_rng(7)
    disp = []
    for i in range(200):
        sim.reset(np.array((-150.0, 0.0)), np.array((0.0, 0.0)), rng)
        for _ in range(60):
            sim.step(np.zeros(2))
        disp.append(sim.cell)
    msd = np.mean(np.sum(np.square(disp), axis=1))
    assert msd == pytest.approx(4 * sim.D_c * 1.0, rel=0.25)  # 2-D: <r^2> = 4 D t


def test_flow_drifts_free_bodies_by_their_coupling():

    sim = make_sim(flow=make("flow", "constant", speed=10.0), diffusion_robot=0.0, diffusion_cell=0.0)
    place(sim, (0.0, -100.0), (0.0, 0.0))
    assert sim.cell_drift == pytest.approx((sim.c_c * 10.0, 0.0))  # what the step below moves it by
    sim.step(np.zeros(2))
    assert (sim.cell_xy[0] / sim.dt) == pytest.approx(sim.c_c * 10.0)
    assert (sim.robot_xy[0] / sim.dt) == pytest.approx(sim.c_r * 10.0 * (1 - 0.25))  # y = -100: profile 3/4


@pytest.mark.parametrize("d", [1, 3])
def test_latency_applies_the_command_computed_d_steps_earlier(d):
    sim = make_sim(flow=make("flow", "none"), latency_steps=d)
    sim.reset(np.array((-50.0, 0.0)), np.array((0.0, 0.0)), np.random.default_rng(0))
    commands = [np.array((4.0 * k, -2.0 * k)) for k in range(1, 8)]  # inside the envelope
    applied = [sim.step(u).copy() for u in commands]
    for k, u in enumerate(applied):
        want = np.zeros(2) if k < d else commands[k - d]  # zeros before the first computed command
        assert np.array_equal(u, want)
    sim.reset(np.array((-50.0, 0.0)), np.array((0.0, 0.0)), np.random.default_rng(0))
    assert np.array_equal(sim.step(np.array((1.0, 1.0))), np.zeros(2))  # a reset empties the pipeline


def test_latency_must_be_a_whole_number_of_steps():
    with pytest.raises(ValueError, match="simulator.latency_steps=1.5 is not allowed"):
        make_sim(latency_steps=1.5)
