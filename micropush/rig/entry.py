"""What the server (python -m micropush.serve) and the rig emulator (python -m micropush.rig)
share: the run config composed for an entry, judged on the positions a rig sends, and a fresh
output directory."""

from __future__ import annotations

import os
from datetime import datetime
from pathlib import Path

from omegaconf import DictConfig, OmegaConf

from micropush.config import compose_run, one_line
from micropush.schema.fields import ConfigError


class ServeError(ValueError):
    """A server that cannot start; one line."""


def compose(overrides: list[str], group: str) -> tuple[DictConfig, dict]:
    """The run config of `overrides` judged on seen positions, with the entry's own `group` node
    (serve or rig); refuses task.judge=truth in one line."""
    from micropush.schema import check_across, validate

    try:
        cfg, choices = compose_run(["task.judge=seen", f"+{group}=default", *overrides])
    except Exception as e:  # noqa: BLE001 - Hydra's composition errors, made one line
        raise ServeError(one_line(e)) from None
    if cfg.task.judge != "seen":
        raise ServeError(f"task.judge={cfg.task.judge} is not allowed with micropush.{group}: a rig has only the "
                         "tracked positions, so the task judges on what it is sent (task.judge=seen)")
    try:
        validate(cfg, across=False)  # every node, the entry's own included
        check_across(run_config(cfg, group))  # and the run's top-level keys and cross-group bounds
    except ConfigError as e:
        raise ServeError(str(e)) from None
    choices.pop(group, None)
    return cfg, choices


def run_config(cfg: DictConfig, group: str) -> DictConfig:
    """The run's config without the entry's own node: what an in-process run composes."""
    tree = OmegaConf.to_container(cfg, resolve=True)
    tree.pop(group, None)
    return OmegaConf.create(tree)


def claim(out: Path, key: str) -> Path:
    """Make `out` this run's: created if need be, and a marker `.claimed` (this pid) made in one
    exclusive step, so that of two runs started at once with one directory the second is refused
    (ServeError, one line) before it writes anything there."""
    out.mkdir(parents=True, exist_ok=True)
    try:
        fd = os.open(out / ".claimed", os.O_CREAT | os.O_EXCL | os.O_WRONLY, 0o644)
    except FileExistsError:
        raise ServeError(f"{key}={str(out)!r} is not allowed: another run writes into it (two runs never share a "
                         "directory)") from None
    with os.fdopen(fd, "w") as fh:
        fh.write(f"{os.getpid()}\n")
    return out


def fresh_dir(key: str, value: str | None, root: str) -> Path:
    """An entry's output directory: `value` if it is new or empty (else ServeError, one line: two
    runs never share a directory), or `<root>/<time>-<pid>`."""
    if value is not None:
        out = Path(value)
        if out.exists() and (not out.is_dir() or any(out.iterdir())):
            raise ServeError(f"{key}={str(out)!r} is not allowed: it exists and is not empty (two runs never "
                             "share a directory)")
        return out
    return Path(root) / f"{datetime.now():%Y-%m-%d_%H-%M-%S.%f}-{os.getpid()}"
