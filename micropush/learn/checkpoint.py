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
FORMAT = 2  # of trainer_state; a resume refuses any other rather than guess what a missing record held


class InUseError(RuntimeError):
    """Another process holds the training directory."""


class FormatError(ValueError):
    """A checkpoint this version does not read: the message is one line."""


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
    """The saved state, or None when there is no complete checkpoint (falls back to `.old`); a
    checkpoint of another format is refused (FormatError).

    A checkpoint is this project's own working state (optimisers, numpy RNG states), loaded with
    `weights_only=False`: it unpickles, so load only checkpoints you wrote. Policies, the files
    users exchange, load with `weights_only=True` (`micropush.control.policy_file`)."""
    directory = Path(directory)
    for d in (directory, directory.with_name(directory.name + ".old")):
        if (d / STATE_FILE).exists():
            state = torch.load(d / STATE_FILE, weights_only=False)
            if not isinstance(state, dict) or state.get("format") != FORMAT:
                found = state.get("format") if isinstance(state, dict) else type(state).__name__
                raise FormatError(f"{str(d)!r} is not allowed: it holds a checkpoint of format {found!r}, this "
                                 f"version reads format {FORMAT}; start the training afresh in another train.dir")
            state["_dir"] = d
            return state
    return None


def trainer_state(trainer) -> dict:
    """Everything a resume of `trainer` (a `micropush.learn.sac.SACTrainer`) needs, but the buffer."""
    return {
        "format": FORMAT, "step": trainer.step, "episodes": trainer.episodes, "updates": trainer.updates,
        "loss": trainer.loss.state_dict(),
        "opt_actor": trainer.opt_actor.state_dict(), "opt_critic": trainer.opt_critic.state_dict(),
        "opt_alpha": trainer.opt_alpha.state_dict(),
        "obs_norm": trainer.obs_norm.state_dict(), "rew_scale": trainer.rew_scale.state_dict(),
        "rng": trainer.rng.bit_generator.state, "env_rng": trainer.env.episode_stream_state,
        "torch_rng": torch.get_rng_state(), "sample_gen": trainer.sample_gen.get_state(),
        "log": trainer.log, "val_rows": trainer.val_rows, "wall_s": trainer.wall_s, "cpu_s": trainer.cpu_s,
        "segments": trainer.segments,
    }


def restore_trainer(trainer, state: dict) -> None:
    """Put a `trainer_state` (from `load`) and its buffer back into `trainer`."""
    trainer.step, trainer.episodes, trainer.updates = state["step"], state["episodes"], state["updates"]
    trainer.loss.load_state_dict(state["loss"])
    trainer.opt_actor.load_state_dict(state["opt_actor"])
    trainer.opt_critic.load_state_dict(state["opt_critic"])
    trainer.opt_alpha.load_state_dict(state["opt_alpha"])
    trainer.obs_norm.load_state_dict(state["obs_norm"])
    trainer.rew_scale.load_state_dict(state["rew_scale"])
    trainer.rng.bit_generator.state = state["rng"]
    trainer.env.episode_stream_state = state["env_rng"]
    torch.set_rng_state(state["torch_rng"])
    trainer.sample_gen.set_state(state["sample_gen"])
    trainer.buffer.loads(state["_dir"] / "buffer")
    trainer.log = [row for row in state["log"] if row["step"] <= trainer.step]
    trainer.val_rows = [row for row in state["val_rows"] if row["step"] <= trainer.step]
    trainer.wall_s, trainer.cpu_s, trainer.segments = state["wall_s"], state["cpu_s"], state["segments"]
