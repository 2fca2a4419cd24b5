"""Tidy result files: atomic writes and the config columns every row carries."""

from __future__ import annotations

import os
import tempfile
from collections.abc import Callable
from pathlib import Path
from typing import Any

import pandas as pd

from micropush.task.pushing import FAILED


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


def current_umask() -> int:
    """The process's umask (read by setting it and putting it back: there is no getter)."""
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def atomic(path: str | os.PathLike, write: Callable[[str], Any]) -> Path:
    """Call `write(tmp)` on a temporary file beside `path`, then rename it onto `path`: readers
    never see a partial file, and a crash leaves the previous one."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    os.close(fd)
    try:
        write(tmp)
        os.chmod(tmp, 0o666 & ~current_umask())  # mkstemp makes it private: give it what open() would
        os.replace(tmp, path)
    finally:
        if os.path.exists(tmp):
            os.remove(tmp)
    return path


def write_atomic(df: pd.DataFrame, path: str | os.PathLike) -> Path:
    """Write a CSV or Parquet file (by suffix) atomically."""
    if Path(path).suffix == ".parquet":
        return atomic(path, lambda tmp: df.to_parquet(tmp, index=False))
    return atomic(path, lambda tmp: df.to_csv(tmp, index=False))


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
