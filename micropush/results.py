"""Tidy result files: atomic writes and the config columns every row carries."""

from __future__ import annotations

import os
import tempfile
from pathlib import Path
from typing import Any

import pandas as pd


def flatten(tree: Any, prefix: str = "") -> dict[str, Any]:
    """Nested dict/list config -> {dotted.key: scalar}; lists become strings, `_target_` is dropped."""
    out: dict[str, Any] = {}
    if isinstance(tree, dict):
        for k, v in tree.items():
            if k == "_target_":
                continue
            out.update(flatten(v, f"{prefix}{k}."))
    elif isinstance(tree, (list, tuple)):
        out[prefix[:-1]] = str(list(tree))
    else:
        out[prefix[:-1]] = tree
    return out


def write_atomic(df: pd.DataFrame, path: str | os.PathLike) -> Path:
    """Write a CSV or Parquet file (by suffix) so that readers never see a partial file."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    os.close(fd)
    try:
        if path.suffix == ".parquet":
            df.to_parquet(tmp, index=False)
        else:
            df.to_csv(tmp, index=False)
        os.replace(tmp, path)
    finally:
        if os.path.exists(tmp):
            os.remove(tmp)
    return path


def summary_table(episodes: pd.DataFrame, by: list[str]) -> pd.DataFrame:
    """Per-group n, success rate, failures, truncations, time and CTE over successes, progress."""
    g = episodes.groupby(by, sort=False)
    succ = episodes[episodes.success == 1].groupby(by, sort=False)
    table = pd.DataFrame({
        "n": g.size(),
        "success": g.success.mean(),
        "failures": g.outcome.apply(lambda s: int((s == "failure").sum())),
        "truncations": g.outcome.apply(lambda s: int((s == "truncated").sum())),
        "time_succ": succ.completion_time_s.mean(),
        "cte_succ": succ.cte_mean.mean(),
        "progress": g.progress.mean(),
        "cmd_var": g.command_variation.mean(),
    })
    if "fallbacks" in episodes:
        table["fallbacks"] = g.fallbacks.sum()
    return table
