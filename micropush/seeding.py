"""The random streams of one episode, from its seed alone (below both evaluation and learning)."""

from __future__ import annotations

import numpy as np


def episode_rngs(seed: int) -> tuple[np.random.Generator, np.random.Generator]:
    """The task's and the controller's generators of episode `seed` (SeedSequence(seed).spawn(2))."""
    task_ss, controller_ss = np.random.SeedSequence(seed).spawn(2)
    return np.random.default_rng(task_ss), np.random.default_rng(controller_ss)
