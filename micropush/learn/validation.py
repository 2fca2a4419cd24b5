"""The training's validation: the current policy paired against the nominal MPC alone.

A validation runs fixed conditions (`train.validation.cells`: a curve at a fixed flow scale, the
rest of the plant as configured, evaluation resets, no plant randomisation) on the seeds
`seed .. seed + episodes - 1` of each cell: never the test seeds 0-19. The MPC alone runs those
episodes once per training (validation_reference.csv); at each validation the policy runs the same
seeds, so every episode is a pair and the difference policy - MPC is free of the seed-to-seed
variance that an unpaired success rate of a few episodes drowns in.

The summary row gives, pooled over the cells, the policy's and the MPC's means and the paired
difference with a 95% percentile-bootstrap interval (micropush.stats.bootstrap_ci over episodes) of:
success (0/1), CTE (px, the episode's mean |e|) and completion time (s, over the seeds both
finished).

How many episodes: the per-episode paired success difference of the stress-trained alpha = 0.30
residuals against the MPC at 1.5x and 2x the flow had a standard deviation of 0.37-0.55 (the
stress study's rows). With 48 pairs the interval's half-width is about 1.96 * 0.5 / sqrt(48) =
0.14, so a +0.15 gain lies outside it; the default is 4 cells x 12 seeds.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from micropush.control.mpc import MPCController
from micropush.control.policy_file import ResidualPolicy
from micropush.control.resrl import ResidualMPCController
from micropush.learn.reward import ReturnMeter, RewardWeights
from micropush.rollout import run_episode
from micropush.stats import bootstrap_ci
from micropush.task.pushing import PushingTask

METRICS = ("success", "cte", "time")


@dataclass
class Cell:
    """One validation condition: its name (curve_flowscale), task and nominal MPC."""

    name: str
    task: PushingTask
    mpc: MPCController


def interval(x: np.ndarray, seed: int, n_resamples: int) -> tuple[float, float]:
    """95% percentile-bootstrap interval of the mean of `x` (NaN for no data; the point for no
    spread): micropush.stats.bootstrap_ci, the studies' own, on the stream of `seed`."""
    x = np.asarray(x, dtype=float)
    if len(x) == 0:
        return math.nan, math.nan
    if len(x) == 1 or np.ptp(x) == 0:
        return float(x[0]), float(x[0])
    _, lo, hi = bootstrap_ci(x, np.random.default_rng(seed), n_boot=n_resamples)
    return lo, hi


class Validation:
    """Paired validation of a training's policies against its nominal MPC alone.

    Args:
        cells: the fixed conditions.
        seeds: the episode seeds, the same in every cell.
        alpha, gate, observe_flow: the residual's settings (as the training's).
        weights, v_max: for the episode's return under the training reward.
        seed: of the bootstrap's resamples (the same at every validation).
    """

    def __init__(self, cells: Sequence[Cell], seeds: Sequence[int], alpha: float, gate: bool, observe_flow: bool,
                 weights: RewardWeights, v_max: float, *, seed: int, n_resamples: int):
        self.cells, self.seeds = list(cells), [int(s) for s in seeds]
        self.alpha, self.gate, self.observe_flow = float(alpha), bool(gate), bool(observe_flow)
        self.weights, self.v_max = weights, float(v_max)
        self.seed, self.n_resamples = int(seed), int(n_resamples)

    def episodes(self, policy: ResidualPolicy | None) -> list[dict]:
        """One row per (cell, seed): success, cte (px), time (s; NaN unless it succeeded), return.
        `policy=None`: the MPC alone (alpha = 0 reproduces it exactly)."""
        rows = []
        for cell in self.cells:
            controller = ResidualMPCController.around(cell.mpc, alpha=0.0 if policy is None else self.alpha, policy=policy,
                                                      gate=self.gate, observe_flow=self.observe_flow)
            meter = ReturnMeter(self.weights, self.v_max)
            for s in self.seeds:
                row, _ = run_episode(cell.task, controller, s, trace=False, meters=[meter])
                rows.append({"cell": cell.name, "seed": s, "success": float(row["success"]), "cte": row["cte_mean"],
                             "time": row["completion_time_s"] if row["success"] else math.nan, "return": row["return"]})
        return rows

    def compare(self, policy_rows: list[dict], reference_rows: list[dict]) -> dict:
        """The summary of a validation: means and paired differences with 95% intervals."""
        ref = {(r["cell"], r["seed"]): r for r in reference_rows}
        pairs = [(r, ref[(r["cell"], r["seed"])]) for r in policy_rows]
        out = {"val_return": float(np.mean([p["return"] for p, _ in pairs]))}
        for k, metric in enumerate(METRICS):
            both = [(p[metric], m[metric]) for p, m in pairs if not (math.isnan(p[metric]) or math.isnan(m[metric]))]
            ours = np.array([p for p, _ in both], dtype=float)
            theirs = np.array([m for _, m in both], dtype=float)
            diff = ours - theirs
            lo, hi = interval(diff, self.seed + k, self.n_resamples)
            out |= {f"val_{metric}": float(ours.mean()) if len(ours) else math.nan,
                    f"val_{metric}_mpc": float(theirs.mean()) if len(theirs) else math.nan,
                    f"val_{metric}_diff": float(diff.mean()) if len(diff) else math.nan,
                    f"val_{metric}_diff_lo": lo, f"val_{metric}_diff_hi": hi}
        out["val_pairs"] = len(pairs)
        return out
