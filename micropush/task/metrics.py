"""Per-episode metrics, accumulated step by step from the true state."""

from __future__ import annotations

import math

import numpy as np


class EpisodeMetrics:
    """Running sums for one episode; `summary()` gives the row of episodes.csv.

    Metrics: success (0/1), outcome, steps, time_s, completion_time_s (NaN unless success),
    cte_mean / cte_max (px, of |e_k| over all steps), progress (A_K / A_target),
    command_variation (mean |u_k - u_{k-1}| over steps k >= 1, px/s; the MicroPush E_dw analogue),
    contact_fraction (share of steps with the true-state contact indicator on).
    """

    def __init__(self, dt: float, target: int):
        self.dt, self.target = float(dt), int(target)
        self.steps = 0
        self.abs_cte_sum = 0.0
        self.cte_steps = 0
        self.abs_cte_max = 0.0
        self.du_sum = 0.0
        self.contact_steps = 0
        self._u_prev: np.ndarray | None = None

    def add(self, u: np.ndarray, cte: float, contact: bool) -> None:
        self.steps += 1
        a = abs(cte)
        if math.isfinite(a):  # an invalid episode's last step has no CTE; its outcome says so
            self.cte_steps += 1
            self.abs_cte_sum += a
            self.abs_cte_max = max(self.abs_cte_max, a)
        if self._u_prev is not None:
            du = math.hypot(u[0] - self._u_prev[0], u[1] - self._u_prev[1])
            self.du_sum += du if math.isfinite(du) else 0.0
        self._u_prev = u
        self.contact_steps += bool(contact)

    def summary(self, outcome: str, advances: int) -> dict:
        n = max(self.steps, 1)
        success = outcome == "success"
        return {
            "outcome": outcome,
            "success": int(success),
            "steps": self.steps,
            "time_s": self.steps * self.dt,
            "completion_time_s": self.steps * self.dt if success else math.nan,
            "cte_mean": self.abs_cte_sum / self.cte_steps if self.cte_steps else math.nan,
            "cte_max": self.abs_cte_max if self.cte_steps else math.nan,
            "progress": min(advances, self.target) / self.target,
            "command_variation": self.du_sum / max(self.steps - 1, 1),
            "contact_fraction": self.contact_steps / n,
        }


def objective(episodes) -> float:
    """A run's score for a hyperparameter search (hydra/sweeper=optuna maximises it), from its
    episode rows (a DataFrame): the success rate, ties broken by the mean CTE (px) at 0.01 per px,
    which never outweighs one episode in 100."""
    return float(episodes.success.mean() - 0.01 * episodes.cte_mean.mean())
