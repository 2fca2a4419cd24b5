"""A run's directory: where it may be, one run in it at a time, and Hydra's record of it.

A run directory is refused in one line if it is empty, the filesystem root, the checkout (the
working directory) or a file. While a run lives it holds an exclusive lock on the directory itself
(`fcntl.flock` on the directory's descriptor: no lock file is written, and the OS drops the lock
when the process ends, killed or not), so a second run into a directory in use is refused before
it writes anything. Hydra's record (`.hydra/config.yaml`, `hydra.yaml`, `overrides.yaml`) is
written by `record` once a run is accepted, so a refused run leaves its directory as it was.
"""

from __future__ import annotations

import fcntl
import os
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

from omegaconf import DictConfig, OmegaConf

RECORD = ".hydra"


class RunDirError(ValueError):
    """A run directory that cannot be used; the message is one line naming it."""


def check(directory: str | os.PathLike, key: str = "hydra.run.dir", probe: bool = False) -> Path:
    """`directory` as a Path, or a one-line RunDirError if no run may write there; `probe`: also
    make it (and the folders above it that are missing) and remove what was made, so that one
    that cannot be made is refused before anything runs."""
    text = str(directory).strip()
    if text in ("", "."):
        raise RunDirError(f"{key}={text!r} is not allowed: a run needs a directory of its own (the default: runs/<time>_<controller>_<curve>)")
    path = Path(text)
    resolved = path.resolve()
    if resolved == Path(resolved.anchor):
        raise RunDirError(f"{key}={text!r} is not allowed: the filesystem root is no run directory")
    if resolved == Path.cwd().resolve() or resolved in Path.cwd().resolve().parents:
        raise RunDirError(f"{key}={text!r} is not allowed: it is the working directory or above it; name a directory "
                          "of its own, e.g. runs/<name>")
    if path.exists() and not path.is_dir():
        raise RunDirError(f"{key}={text!r} is not allowed: it is a file, not a directory")
    if probe and not path.exists():
        missing = [p for p in (resolved, *resolved.parents) if not p.exists()]
        try:
            resolved.mkdir(parents=True)
        except OSError as e:
            raise RunDirError(f"{key}={text!r} is not allowed: it cannot be made ({e.strerror})") from None
        for made in missing:  # deepest first: the probe leaves nothing behind
            made.rmdir()
    return path


@contextmanager
def exclusive(directory: str | os.PathLike, key: str = "hydra.run.dir", what: str = "run") -> Iterator[None]:
    """Hold an exclusive lock on `directory` (made if missing) for the block; one-line
    RunDirError if another process holds it."""
    path = Path(directory)
    try:
        path.mkdir(parents=True, exist_ok=True)
        fd = os.open(path, os.O_RDONLY | os.O_DIRECTORY)
    except OSError as e:
        raise RunDirError(f"{key}={str(directory)!r} is not allowed: cannot make or open it ({e.strerror})") from None
    try:
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            raise RunDirError(f"{key}={str(directory)!r} is not allowed: another {what} is using it; wait for it to "
                              f"end, or set another {key}") from None
        yield
    finally:
        os.close(fd)  # closing the descriptor drops the lock


def record(directory: str | os.PathLike, cfg: DictConfig, hydra_cfg: DictConfig | None, overrides: list[str]) -> None:
    """Hydra's record of an accepted run in `directory`/.hydra (what Hydra itself writes, unresolved)."""
    from micropush.atomic import atomic

    out = Path(directory) / RECORD
    files = {"config.yaml": OmegaConf.to_yaml(cfg), "overrides.yaml": OmegaConf.to_yaml(OmegaConf.create(list(overrides)))}
    if hydra_cfg is not None:
        files["hydra.yaml"] = OmegaConf.to_yaml(OmegaConf.create({"hydra": OmegaConf.to_container(hydra_cfg)}))
    for name, text in files.items():
        atomic(out / name, lambda tmp, text=text: Path(tmp).write_text(text))
