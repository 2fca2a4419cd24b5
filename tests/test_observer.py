"""The drift observer (micropush.sensing.observer): what it estimates, and who may read it."""

from __future__ import annotations

import numpy as np
import pytest

from micropush.build import Builder
from micropush.config import compose_run
from micropush.rollout import Episode

EXACT = ["simulator.diffusion_robot=0", "simulator.diffusion_cell=0", "simulator.position_noise=0",
         "sensing.observe_drift=true"]


def test_a_steady_flow_is_estimated_in_contact_and_out_of_it():
    """A constant 8 px/s flow, no noise or Brownian motion: the PID pushes the cell along clover
    (in contact most of the time), and the estimate settles on the true centreline speed."""
    cfg, _ = compose_run(["controller=pid", "curve=clover", "flow=constant", "flow.speed=8.0", *EXACT])
    task, controller = Builder(cfg)()
    episode = Episode(task, controller, 0, False)
    estimates, contact = [], []
    for _ in range(900):
        episode.step()
        estimates.append(task.plant.observer.flow_speed)
        contact.append(task.plant.in_contact)
    late = np.array(estimates[300:])
    assert np.mean(contact[300:]) > 0.5  # mostly pushing
    assert np.abs(late - 8.0).max() < 0.5, np.abs(late - 8.0).max()
    assert abs(task.plant.observer.drift_c[0] - task.plant.cell_drift[0]) < 0.5


def test_no_flow_is_estimated_as_none():
    cfg, _ = compose_run(["controller=pid", "curve=clover", "flow=none", *EXACT])
    task, controller = Builder(cfg)()
    episode = Episode(task, controller, 0, False)
    for _ in range(600):
        episode.step()
    assert abs(task.plant.observer.flow_speed) < 0.05
    assert np.isfinite(episode.obs.flow_estimate)


def test_the_observed_mpc_reads_the_estimate_and_not_the_measurement():
    cfg, _ = compose_run(["controller=mpc", "controller.flow_model=observed", "flow=poiseuille",
                          "sensing.observe_drift=true"])
    task, controller = Builder(cfg)()
    obs = task.reset(np.random.default_rng(0))
    assert controller.flow_speed(obs) == obs.flow_estimate != obs.flow_speed


@pytest.mark.parametrize("overrides, key", [
    (["controller=mpc", "controller.flow_model=observed"], "controller.flow_model=observed"),
    (["controller=pid", "controller.drift_feedforward=true"], "controller.drift_feedforward=true"),
    (["controller=resrl", "controller/nominal=mpc", "controller.mpc.flow_model=observed"], "controller.mpc.flow_model"),
    (["sensing.observe_drift=true", "sensing.observer_tau=0"], "sensing.observer_tau=0"),
])
def test_reading_an_estimate_nobody_makes_is_refused_in_one_line(overrides, key):
    from micropush.run import precheck

    with pytest.raises(SystemExit) as e:
        precheck(overrides)
    assert e.value.code == 2 and key in e.value.micropush_message
