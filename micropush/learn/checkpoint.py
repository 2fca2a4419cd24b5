"""Atomic checkpoints: a directory swapped in whole, so a kill mid-write leaves the last good one."""

from __future__ import annotations

import shutil
from collections.abc import Callable
from pathlib import Path

import torch

STATE_FILE = "state.pt"


def save(directory: Path, state: dict, extra: Callable[[Path], None] | None = None) -> None:
    """Write `state` (torch.save) and whatever `extra(tmp_dir)` writes, then swap the directory in."""
    directory = Path(directory)
    tmp = directory.with_name(directory.name + ".tmp")
    old = directory.with_name(directory.name + ".old")
    shutil.rmtree(tmp, ignore_errors=True)
    tmp.mkdir(parents=True)
    torch.save(state, tmp / STATE_FILE)
    if extra is not None:
        extra(tmp)
    shutil.rmtree(old, ignore_errors=True)
    if directory.exists():
        directory.rename(old)
    tmp.rename(directory)
    shutil.rmtree(old, ignore_errors=True)


def load(directory: Path) -> dict | None:
    """The saved state, or None when there is no complete checkpoint (falls back to `.old`)."""
    directory = Path(directory)
    for d in (directory, directory.with_name(directory.name + ".old")):
        if (d / STATE_FILE).exists():
            state = torch.load(d / STATE_FILE, weights_only=False)
            state["_dir"] = d
            return state
    return None
