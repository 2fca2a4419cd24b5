"""Atomic checkpoints: a directory swapped in whole, so a kill mid-write leaves the last good one."""

from __future__ import annotations

import fcntl
import os
import shutil
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path

import torch

STATE_FILE = "state.pt"
LOCK_FILE = "train.lock"


class InUseError(RuntimeError):
    """Another process holds the training directory."""


@contextmanager
def exclusive(directory: Path) -> Iterator[None]:
    """Hold `directory`/train.lock for the block: two trainings in one directory would overwrite
    each other's checkpoints. The OS drops the lock when its process ends, killed or not."""
    directory = Path(directory)
    directory.mkdir(parents=True, exist_ok=True)
    with open(directory / LOCK_FILE, "a+") as f:
        try:
            fcntl.flock(f, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            f.seek(0)
            raise InUseError(f"train.dir={str(directory)!r} is in use by another training (pid {f.read().strip() or '?'}): "
                             "wait for it to end or stop it, or set another train.dir") from None
        f.truncate(0)
        f.write(str(os.getpid()))
        f.flush()
        try:
            yield
        finally:
            fcntl.flock(f, fcntl.LOCK_UN)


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
