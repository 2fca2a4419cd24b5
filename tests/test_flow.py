"""The flow models (model.md section 4)."""

import math

import numpy as np
import pytest
from conftest import make_controller, make_sim, make_task

from micropush.config import make


def run(flow, seed, n=2000, dt=1 / 60):
    flow.reset(np.random.default_rng(seed))
    out = [flow.speed]
    for _ in range(n):
        flow.advance(dt)
        out.append(flow.speed)
    return np.array(out)


def test_poiseuille_stays_in_bounds_and_uses_them():
    speeds = run(make("flow", "poiseuille", sigma=20.0), seed=1, n=20000)
    assert speeds.min() >= -10.8 and speeds.max() <= 10.8
    assert speeds.max() - speeds.min() > 15.0


def test_poiseuille_relaxation_time_constant():
    flow = make("flow", "poiseuille", sigma=0.0)
    flow.reset(np.random.default_rng(0))
    flow.process.value, flow.process.target = 0.0, 10.0
    dt, tau = 1 / 60, 1.2
    for _ in range(72):  # 1.2 s = one time constant
        flow.advance(dt)
    assert flow.speed == pytest.approx(10.0 * (1 - math.exp(-72 * dt / tau)), rel=1e-9)
    assert flow.speed == pytest.approx(10.0 * (1 - math.exp(-1)), rel=1e-9)


def test_poiseuille_is_reproducible_per_seed():
    a, b, c = run(make("flow", "poiseuille"), 5), run(make("flow", "poiseuille"), 5), run(make("flow", "poiseuille"), 6)
    assert np.array_equal(a, b)
    assert not np.array_equal(a, c)


def test_poiseuille_initial_speed_is_uniform_in_bounds():
    starts = [run(make("flow", "poiseuille"), s, n=0)[0] for s in range(400)]
    assert min(starts) >= -10.8 and max(starts) <= 10.8
    assert np.mean(starts) == pytest.approx(0.0, abs=1.0)
    assert np.std(starts) == pytest.approx(21.6 / math.sqrt(12), rel=0.15)


def test_profile_is_parabolic_and_zero_at_walls():
    flow = make("flow", "constant", speed=8.0, half_width=200.0)
    assert flow.velocity(50.0, 0.0) == (8.0, 0.0)
    assert flow.velocity(0.0, 100.0)[0] == pytest.approx(6.0)
    assert flow.velocity(0.0, -200.0)[0] == 0.0
    assert flow.velocity(0.0, 250.0) == (0.0, 0.0)


def test_tilted_channel_flows_along_its_axis():
    flow = make("flow", "constant", speed=4.0, axis_deg=90.0, half_width=100.0)
    vx, vy = flow.velocity(50.0, 0.0)
    assert vx == pytest.approx(0.0, abs=1e-12) and vy == pytest.approx(3.0)


def test_no_flow_is_zero():
    flow = make("flow", "none")
    flow.reset(np.random.default_rng(0))
    flow.advance(1 / 60)
    assert flow.velocity(0.0, 0.0) == (0.0, 0.0)


def test_bad_bounds_rejected():
    with pytest.raises(ValueError, match="u_min"):
        make("flow", "poiseuille", u_min=5.0, u_max=1.0)


@pytest.mark.parametrize("scale", [0.0, 0.5, 1.5, 3.0])
def test_flow_scale_multiplies_the_same_seeds_flow(scale):
    one = run(make("flow", "poiseuille"), 7)
    scaled = run(make("flow", "poiseuille", scale=scale), 7)
    assert np.array_equal(scaled, scale * one)  # paired across scales: exactly k times
    assert np.array_equal(run(make("flow", "constant", speed=4.0, scale=scale), 0, n=3), np.full(4, 4.0 * scale))


def test_flow_scale_widens_the_bounds_and_the_noise():
    speeds = run(make("flow", "poiseuille", sigma=20.0, scale=2.0), seed=1, n=20000)
    assert speeds.min() >= -21.6 and speeds.max() <= 21.6 and speeds.max() - speeds.min() > 30.0


def test_turning_flow_turns_within_its_range_and_keeps_the_speed_process():
    flow = make("flow", "poiseuille_turning", angle_range_deg=30.0)
    flow.reset(np.random.default_rng(3))
    angles, speeds = [], []
    for _ in range(6000):
        flow.advance(1 / 60)
        angles.append(flow.angle_deg)
        speeds.append(flow.speed)
        vx, vy = flow.velocity(0.0, 0.0)
        assert math.hypot(vx, vy) == pytest.approx(abs(flow.speed), abs=1e-9)
        if flow.speed:
            assert math.degrees(math.atan2(vy * np.sign(flow.speed), vx * np.sign(flow.speed))) == pytest.approx(flow.angle_deg)
    assert min(angles) >= -30.0 and max(angles) <= 30.0 and max(angles) - min(angles) > 20.0
    assert max(speeds) <= 10.8 and min(speeds) >= -10.8


def test_negative_scale_rejected():
    with pytest.raises(ValueError, match="flow.scale=-1"):
        make("flow", "poiseuille", scale=-1.0)


def test_flow_scale_is_paired_on_the_episode_trace():
    """Seed s's flow at scale k is exactly k times its flow at scale 1, as an episode records it."""
    from micropush.rollout import run_episode

    def flow_trace(scale):
        task = make_task(make_sim(flow=make("flow", "poiseuille", scale=scale)), make("curve", "clover"), max_steps=300)
        return run_episode(task, make_controller("pid"), seed=11)[1]["flow_speed"]

    one, two = flow_trace(1.0), flow_trace(2.0)
    assert len(one) == len(two) == 300 and np.array_equal(two, 2.0 * one) and np.abs(one).max() > 1.0


def test_the_noisy_target_stays_within_the_bounds_at_a_large_sigma():
    from micropush.sim.flow import RelaxationProcess

    p = RelaxationProcess(-10.8, 10.8, tau=1.2, sigma=60.0)
    p.reset(np.random.default_rng(0))
    targets, values = [], []
    for _ in range(20000):
        values.append(p.advance(0.05))
        targets.append(p.target)
    targets, values = np.array(targets), np.array(values)
    assert targets.min() >= -10.8 and targets.max() <= 10.8
    assert values.min() >= -10.8 and values.max() <= 10.8
    # at this sigma the unclipped walk would leave the bounds within a few steps: the clip is hit
    assert (targets == 10.8).sum() > 100 and (targets == -10.8).sum() > 100
