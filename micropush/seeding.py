"""The random streams of one episode, from its seed alone (below both evaluation and learning), and
the block-buffered normal draws the plant and its sensing take from them.

The simulator needs about twenty scalar normals per control step; one Generator call per scalar
costs more than the physics, so draws are taken in blocks. The sequence depends only on the
generator's seed, never on how it is consumed.
"""

from __future__ import annotations

import numpy as np


def episode_rngs(seed: int) -> tuple[np.random.Generator, np.random.Generator]:
    """The task's and the controller's generators of episode `seed` (SeedSequence(seed).spawn(2))."""
    task_ss, controller_ss = np.random.SeedSequence(seed).spawn(2)
    return np.random.default_rng(task_ss), np.random.default_rng(controller_ss)


class NormalStream:
    """Standard-normal scalars from one explicit generator, drawn in blocks."""

    def __init__(self, rng: np.random.Generator, block: int = 4096):
        self._rng = rng
        self._block = block
        self._buf: list[float] = []
        self._i = 0

    def next(self) -> float:
        if self._i >= len(self._buf):
            self._buf = self._rng.standard_normal(self._block).tolist()
            self._i = 0
        x = self._buf[self._i]
        self._i += 1
        return x
