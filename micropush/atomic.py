"""Atomic file writes: a reader never sees a partial file, and a crash leaves the previous one."""

from __future__ import annotations

import os
import tempfile
from collections.abc import Callable
from pathlib import Path
from typing import Any

import pandas as pd


def current_umask() -> int:
    """The process's umask (read by setting it and putting it back: there is no getter)."""
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def atomic(path: str | os.PathLike, write: Callable[[str], Any], replace: bool = True) -> Path:
    """Call `write(tmp)` on a temporary file beside `path`, then rename it onto `path`: readers
    never see a partial file, and a crash leaves the previous one. `replace=False`: `path` must not
    exist, checked and claimed in one step (a hard link), so that of two writers at once one gets
    FileExistsError rather than both "writing" and one losing."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    os.close(fd)
    try:
        write(tmp)
        os.chmod(tmp, 0o666 & ~current_umask())  # mkstemp makes it private: give it what open() would
        if replace:
            os.replace(tmp, path)
        else:
            os.link(tmp, path)  # FileExistsError where another writer was first
    finally:
        if os.path.exists(tmp):
            os.remove(tmp)
    return path


def write_atomic(df: pd.DataFrame, path: str | os.PathLike) -> Path:
    """Write a CSV or Parquet file (by suffix) atomically."""
    if Path(path).suffix == ".parquet":
        return atomic(path, lambda tmp: df.to_parquet(tmp, index=False))
    return atomic(path, lambda tmp: df.to_csv(tmp, index=False))
