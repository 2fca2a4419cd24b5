"""The episode's random streams come from its seed alone."""

import numpy as np
from conftest import make_controller, make_sim, make_task

from micropush.config import make
from micropush.seeding import episode_rngs


def test_two_seeds_draw_differently_and_one_seed_draws_the_same():
    (t0, c0), (t1, c1), (t0b, c0b) = episode_rngs(0), episode_rngs(1), episode_rngs(0)
    a, b, again = t0.random(8), t1.random(8), t0b.random(8)
    assert not np.array_equal(a, b) and np.array_equal(a, again)
    ca, cb = c0.random(8), c1.random(8)
    assert not np.array_equal(ca, cb) and np.array_equal(ca, c0b.random(8))
    # the task's and the controller's streams of one episode are not the same stream either
    assert not np.array_equal(a, ca)


def test_an_episode_is_its_seeds_and_two_seeds_are_two_episodes():
    from micropush.rollout import run_episode

    task = make_task(make_sim(flow=make("flow", "poiseuille")), make("curve", "circle"), max_steps=20)
    ctl = make_controller("pid")
    runs = [run_episode(task, ctl, seed)[1] for seed in (0, 1, 0)]
    first, other, again = (np.stack([r["cell_x"], r["cell_y"], r["flow_speed"]]) for r in runs)
    assert np.array_equal(first, again) and not np.array_equal(first, other)
