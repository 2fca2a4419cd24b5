"""Running normalisers: observations (mean/variance) and rewards (scale of the discounted return).

Statistics update during training only; `state_dict` / `load_state_dict` carry them through
checkpoints and into the exported policy, where they are frozen.
"""

from __future__ import annotations

import numpy as np


class RunningMeanStd:
    """Parallel-Welford running mean and variance of vectors (float64)."""

    def __init__(self, shape: tuple[int, ...] = (), eps: float = 1e-4):
        self.mean = np.zeros(shape)
        self.var = np.ones(shape)
        self.count = eps

    def update(self, x: np.ndarray) -> None:
        x = np.asarray(x, dtype=float).reshape((-1,) + self.mean.shape)
        b_mean, b_var, n = x.mean(axis=0), x.var(axis=0), x.shape[0]
        delta = b_mean - self.mean
        total = self.count + n
        self.mean = self.mean + delta * n / total
        m2 = self.var * self.count + b_var * n + delta**2 * self.count * n / total
        self.var = m2 / total
        self.count = total

    def state_dict(self) -> dict:
        return {"mean": self.mean.copy(), "var": self.var.copy(), "count": self.count}

    def load_state_dict(self, state: dict) -> None:
        self.mean = np.asarray(state["mean"], dtype=float).copy()
        self.var = np.asarray(state["var"], dtype=float).copy()
        self.count = float(state["count"])


class ObservationNorm(RunningMeanStd):
    """(x - mean) / sqrt(var + eps), clipped to +-clip."""

    def __init__(self, dim: int, clip: float = 10.0, eps: float = 1e-8):
        super().__init__((dim,))
        self.clip, self.eps = float(clip), float(eps)

    def __call__(self, x: np.ndarray) -> np.ndarray:
        return np.clip((x - self.mean) / np.sqrt(self.var + self.eps), -self.clip, self.clip)


class RewardScale:
    """Divides rewards by the running std of the discounted return (as SB3's VecNormalize)."""

    def __init__(self, gamma: float, clip: float = 10.0, eps: float = 1e-8):
        self.gamma, self.clip, self.eps = float(gamma), float(clip), float(eps)
        self.stats = RunningMeanStd(())
        self.ret = 0.0

    def observe(self, r: float, done: bool) -> None:
        self.ret = self.ret * self.gamma + r
        self.stats.update(np.array([self.ret]))
        if done:
            self.ret = 0.0

    def end_episode(self) -> None:
        """An episode cut from outside (a checkpoint's time-limit cut): restart the return."""
        self.ret = 0.0

    def __call__(self, r):
        return np.clip(r / np.sqrt(self.stats.var + self.eps), -self.clip, self.clip)

    def state_dict(self) -> dict:
        return {"stats": self.stats.state_dict(), "ret": self.ret}

    def load_state_dict(self, state: dict) -> None:
        self.stats.load_state_dict(state["stats"])
        self.ret = float(state["ret"])
