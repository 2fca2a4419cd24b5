"""Delay compensation (micropush.sensing.predictor) and the controllers at the step they run at."""

from __future__ import annotations

import math

import numpy as np
import pytest

from micropush.build import build_controller, build_task
from micropush.config import compose_config, compose_run
from micropush.control.mpc import control_step_rule
from micropush.control.pid import discretised_gain
from micropush.seeding import episode_rngs
from micropush.sensing.predictor import DelayPredictor
from micropush.sensing.state import Seen

EXACT = ["flow=none", "simulator.diffusion_robot=0", "simulator.diffusion_cell=0", "simulator.position_noise=0"]


def test_no_delay_is_no_prediction():
    p = DelayPredictor(17.0, 0.1, (0.2, 0.8), 0.05, 4)
    p.reset(0, 1 / 60)
    seen = Seen((1.0, 2.0), (30.0, 2.0), [3.0, 4.0], [0.5, 0.0])
    p.record((40.0, 0.0))
    assert p.predict(seen) is seen


@pytest.mark.parametrize("d", [1, 3, 6])
def test_a_free_robot_is_predicted_where_the_plant_puts_it_d_steps_later(d):
    """No noise, no flow, no Brownian motion, no contact: the nominal model is the plant, so the
    prediction at step k is the true position at k + d (the actuation lag included)."""
    cfg = compose_config([*EXACT, "controller=pid", f"simulator.latency_steps={d}", "sensing.predict=true"])
    sim = build_task(cfg).plant
    sim.reset(np.array((0.0, 0.0)), np.array((150.0, 150.0)), np.random.default_rng(0))
    rng = np.random.default_rng(1)
    seen, true = [], []
    for k in range(120):
        sim.step(rng.uniform(-40, 40, 2) if k % 10 == 0 else sim.u_sent)  # a command held 10 steps, then another
        seen.append(sim.observe().p_r)
        true.append(sim.robot)
    err = np.hypot(*(np.array(seen[:-d]) - np.array(true[d:])).T)
    assert err.max() < 1e-6, err.max()
    late = np.hypot(*(np.array(seen) - np.array(true)).T)
    assert late.max() > 0.5 * d  # what was predicted is not where the robot is now


def test_the_camera_estimate_carried_by_the_predictor_beats_constant_velocity():
    """24 fps, three frames late, the PID pushing on clover: the controller's view against the
    true state at the instant its command acts, with and without the predictor."""
    errs = {}
    for predict in (True, False):
        cfg, _ = compose_run(["controller=pid", "curve=clover", "sensing=camera", "sensing.frame_rate=24",
                              "sensing.latency=3", "simulator.latency_steps=1", f"sensing.predict={predict}"])
        task, controller = build_task(cfg), build_controller(cfg)
        task_rng, controller_rng = episode_rngs(0)
        obs = task.reset(task_rng)
        controller.reset(controller_rng)
        seen, true = [], []
        for _ in range(150):
            task.step(controller.act(obs))
            obs = task.observe()
            seen.append(obs.p_r)
            true.append(task.plant.robot)
        errs[predict] = float(np.median(np.hypot(*(np.array(seen[:-1]) - np.array(true[1:])).T)))
    assert errs[True] < 0.6 * errs[False], errs


def test_the_pid_gains_are_discretised_for_the_step_and_unchanged_at_the_tuned_one():
    assert discretised_gain(15.0, 1 / 60, 1 / 60) == 15.0
    k = discretised_gain(15.0, 1 / 60, 1 / 24)
    assert (1 - k / 24) == pytest.approx((1 - 15 / 60) ** (60 / 24))  # the same decay per second
    assert discretised_gain(90.0, 1 / 60, 1 / 24) == 24.0  # dead beat stays dead beat


def test_the_mpc_horizon_follows_the_control_step_by_one_rule():
    assert control_step_rule(6, 1 / 60, 1 / 60, 1 / 60) == (6, 1 / 60)
    assert control_step_rule(6, 1 / 60, 1 / 60, 1 / 24) == (3, 1 / 24)       # 0.125 s >= the tuned 0.1 s
    assert control_step_rule(6, 0.05, 1 / 60, 1 / 24) == (3, 0.125)          # three control steps a model step


@pytest.mark.parametrize("controller", ["pid", "pid_stress", "mpc", "mpc_stress", "resrl"])
@pytest.mark.parametrize("fps", [60, 24])
def test_each_controller_is_built_for_the_step_it_runs_at(controller, fps):
    """No silent 60 Hz: each controller composed at 24 and 60 fps is built with that step."""
    cfg, _ = compose_run([f"controller={controller}", "sensing=camera", f"sensing.frame_rate={fps}"])
    c = build_controller(cfg)
    dt = 1.0 / fps
    mpc = getattr(c, "mpc", c)
    pid = getattr(mpc, "pid", mpc)
    assert pid.dt == pytest.approx(dt)
    tuned = cfg.controller.get("mpc", cfg.controller)
    gains = tuned.get("fallback", tuned)
    assert pid.kp == pytest.approx(discretised_gain(float(gains.kp), 1 / 60, dt))
    if hasattr(mpc, "H"):
        assert (mpc.H, mpc.model_dt) == pytest.approx(control_step_rule(int(tuned.horizon), float(tuned.model_dt),
                                                                        1 / 60, dt))
        assert mpc.problem.dt == pytest.approx(mpc.model_dt) if hasattr(mpc.problem, "dt") else True
    if controller == "resrl":
        assert c.dt == pytest.approx(dt) and c.trained_dt == pytest.approx(1 / 60)  # the shipped policy's
    if fps == 60:
        assert pid.kp == float(gains.kp)  # at the tuned step, the tuned values bit for bit


def test_the_delay_aware_mpc_leaves_the_actuators_latency_to_itself():
    cfg, _ = compose_run(["controller=mpc", "controller.delay_aware=true", "simulator.latency_steps=3",
                          "sensing=camera", "sensing.frame_rate=24", "sensing.latency=2"])
    task, controller = build_task(cfg), build_controller(cfg)
    task_rng, controller_rng = episode_rngs(0)
    obs = task.reset(task_rng)
    controller.reset(controller_rng)
    assert task.plant.predictor.frames == 2 and controller.latency == 3  # the camera's two, the coil's three
    for _ in range(30):
        task.step(controller.act(obs))
        obs = task.observe()
    assert len(controller._pending._sent) == 3 and math.isfinite(controller.u_prev[0])
