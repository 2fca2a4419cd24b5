"""The per-group summary of episode rows (a run's printed summary and summary.csv)."""

from __future__ import annotations

import pandas as pd

from micropush.task.pushing import FAILED


def summary_table(episodes: pd.DataFrame, by: list[str]) -> pd.DataFrame:
    """Per-group n, success rate, failures (an invalid episode is one), truncations, time and CTE
    over successes, progress."""
    g = episodes.groupby(by, sort=False)
    succ = episodes[episodes.success == 1].groupby(by, sort=False)
    table = pd.DataFrame({
        "n": g.size(),
        "success": g.success.mean(),
        "failures": g.outcome.apply(lambda s: int(s.isin(FAILED).sum())),
        "truncations": g.outcome.apply(lambda s: int((s == "truncated").sum())),
        "time_succ": succ.completion_time_s.mean(),
        "cte_succ": succ.cte_mean.mean(),
        "progress": g.progress.mean(),
        "cmd_var": g.command_variation.mean(),
    })
    if "fallbacks" in episodes:
        table["fallbacks"] = g.fallbacks.sum(min_count=1)  # NaN for a controller without a solver
    return table
