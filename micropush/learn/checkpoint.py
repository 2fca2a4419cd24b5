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
    """The saved state, or None when there is no complete checkpoint (falls back to `.old`).

    A checkpoint is this project's own working state (optimisers, numpy RNG states), loaded with
    `weights_only=False`: it unpickles, so load only checkpoints you wrote. Policies, the files
    users exchange, load with `weights_only=True` (`micropush.control.policy_file`)."""
    directory = Path(directory)
    for d in (directory, directory.with_name(directory.name + ".old")):
        if (d / STATE_FILE).exists():
            state = torch.load(d / STATE_FILE, weights_only=False)
            state["_dir"] = d
            return state
    return None


def trainer_state(trainer) -> dict:
    """Everything a resume of `trainer` (a `micropush.learn.sac.SACTrainer`) needs, but the buffer."""
    return {
        "step": trainer.step, "episodes": trainer.episodes, "updates": trainer.updates,
        "loss": trainer.loss.state_dict(),
        "opt_actor": trainer.opt_actor.state_dict(), "opt_critic": trainer.opt_critic.state_dict(),
        "opt_alpha": trainer.opt_alpha.state_dict(),
        "obs_norm": trainer.obs_norm.state_dict(), "rew_scale": trainer.rew_scale.state_dict(),
        "rng": trainer.rng.bit_generator.state, "env_rng": trainer.env.episode_stream_state,
        "torch_rng": torch.get_rng_state(), "sample_gen": trainer.sample_gen.get_state(),
        "log": trainer.log, "val_rows": trainer.val_rows, "wall_s": trainer.wall_s, "wall_from_step": trainer.wall_from_step,
        "cpu_s": trainer.cpu_s, "cpu_from_step": trainer.cpu_from_step,
        "segments": trainer.segments,
    }


def restore_trainer(trainer, state: dict) -> None:
    """Put a `trainer_state` (from `load`) and its buffer back into `trainer`."""
    trainer.step, trainer.episodes, trainer.updates = state["step"], state["episodes"], state["updates"]
    trainer.loss.load_state_dict(state["loss"])
    trainer.opt_actor.load_state_dict(state["opt_actor"])
    trainer.opt_critic.load_state_dict(state["opt_critic"])
    trainer.opt_alpha.load_state_dict(state["opt_alpha"])
    for opt in (trainer.opt_actor, trainer.opt_critic, trainer.opt_alpha):
        for group in opt.param_groups:  # checkpoints written before fused Adam carry fused=None
            group["fused"], group["foreach"] = True, None
    trainer.obs_norm.load_state_dict(state["obs_norm"])
    trainer.rew_scale.load_state_dict(state["rew_scale"])
    trainer.rng.bit_generator.state = state["rng"]
    trainer.env.episode_stream_state = state["env_rng"]
    torch.set_rng_state(state["torch_rng"])
    trainer.sample_gen.set_state(state["sample_gen"])
    trainer.buffer.loads(state["_dir"] / "buffer")
    trainer.log = [row for row in state["log"] if row["step"] <= trainer.step]
    trainer.val_rows = [row for row in state.get("val_rows", []) if row["step"] <= trainer.step]
    # checkpoints from before these records: the wall time and code of those steps are unknown
    trainer.wall_s = state.get("wall_s", 0.0)
    trainer.wall_from_step = state.get("wall_from_step", trainer.step)
    trainer.cpu_s = state.get("cpu_s", 0.0)
    trainer.cpu_from_step = state.get("cpu_from_step", trainer.step)
    trainer.segments = state.get("segments", [{"from_step": 0, "commit": "unrecorded", "loss": "unrecorded"}])
