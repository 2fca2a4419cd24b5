"""The shaped reward of the paper's Sec. IV-C (model.md section 8)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class RewardWeights:
    """Coefficients [paper]: progress, waypoint, tracking (per px), time, residual magnitude and
    smoothness (per (px/s / v_max)^2), success and failure terminals. A training builds them from
    the `reward` config group (conf/reward/paper.yaml); the defaults here are the same values."""

    progress: float
    waypoint: float
    track: float
    time: float
    residual: float
    residual_smooth: float
    success: float
    failure: float


def reward(w: RewardWeights, d_prev: float, d_now: float, advances: int, cte: float,
           du: np.ndarray, du_prev: np.ndarray, outcome: str, v_max: float) -> float:
    """r_k = w_prog (d_{k-1} - d_k) + w_wp dn - w_track |e| - w_time - w_du |du|^2 - w_dus |du - du_prev|^2 + terminal.

    d: distance (px) of the cell to the active waypoint before / after the step; du, du_prev:
    applied residuals (px/s), scaled by 1/v_max here; outcome "success" (+r_succ), "failure"
    (-r_fail) or anything else (0, truncation included).
    """
    a = np.asarray(du) / v_max
    b = np.asarray(du_prev) / v_max
    r = (w.progress * (d_prev - d_now) + w.waypoint * advances - w.track * abs(cte) - w.time
         - w.residual * float(a @ a) - w.residual_smooth * float((a - b) @ (a - b)))
    if outcome == "success":
        r += w.success
    elif outcome == "failure":
        r -= w.failure
    return float(r)


class ReturnMeter:
    """The episode's undiscounted return under `reward`, as a `micropush.rollout.Meter` of a
    ResRL-MPC rollout (the training evaluation's eval_return): the same terms as the environment."""

    def __init__(self, weights: RewardWeights, v_max: float):
        self.weights, self.v_max = weights, float(v_max)

    def start(self, task, controller) -> None:
        self.total = 0.0
        self.d_prev = task.tracker.distance(task.judged_cell())
        self.du_prev = np.zeros(2)

    def add(self, result, task, controller) -> None:
        du = controller.residual
        self.total += reward(self.weights, self.d_prev, result.distance, result.advances, result.cte, du,
                             self.du_prev, result.outcome, self.v_max)
        self.d_prev, self.du_prev = result.distance, du

    def summary(self) -> dict:
        return {"return": self.total}
