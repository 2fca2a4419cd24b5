"""Optional experiment tracking: the `logger` config group sends a run's numbers to the tool a user
already runs, through TorchRL's loggers (`torchrl.record.loggers`), or as CSV files.

    logger=csv            (the default) <run dir>/logs/scalars/<name>.csv, one `step,value` line each
                          (`CSVLogger` below: TorchRL's CSVLogger's files, without importing torch)
    logger=tensorboard    runs/tensorboard/<run name>/ (tensorboard --logdir runs/tensorboard)
    logger=mlflow         a local MLflow store, runs/mlflow.db (mlflow ui --backend-store-uri sqlite:///runs/mlflow.db)
    logger=none           nothing

A training logs each row of its eval.csv at its step as `train/<column>` (the paired validation's
differences against the MPC with their intervals, the losses, steps/s) and, with train.final_eval,
its test-seed summary as `eval/<column>`; an evaluation logs its summary (`eval/success`,
`eval/cte_succ` in px, `eval/time_succ` in s, ...) at step 0. Both log their config as
hyperparameters. The result files
(episodes.csv, eval.csv) stay the record: the logger only mirrors them, and its settings are kept
out of the result rows (changing the logger changes nothing a run computes).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
from omegaconf import DictConfig, OmegaConf

EXTRA = "pip install 'micropush[tracking]'"


class TrackingError(ValueError):
    """A logger that cannot be built: the message is one line."""


class CSVLogger:
    """logger=csv: each scalar as `<log_dir>/<exp_name>/scalars/<name>.csv`, a `step,value` line per
    entry, and the hyperparameters as `texts/hparams0.txt` (`key: value` lines, sorted): the files
    and the interface (`log_scalar`, `log_hparams`) of TorchRL's CSVLogger, which imports torch and
    tensordict (about 4 s of a short evaluation's start) for what are two text files."""

    def __init__(self, exp_name: str, log_dir: str):
        self.exp_name, self.log_dir = str(exp_name), str(log_dir)
        self.root = Path(self.log_dir) / self.exp_name
        for sub in ("scalars", "texts"):
            (self.root / sub).mkdir(parents=True, exist_ok=True)

    def log_scalar(self, name: str, value: float, step: int = 0) -> None:
        path = self.root / "scalars" / f"{name}.csv"
        path.parent.mkdir(parents=True, exist_ok=True)
        with open(path, "a") as f:  # appended and closed at once: a killed run keeps every line it logged
            f.write(f"{int(step)},{float(value)}\n")

    def log_hparams(self, values: dict) -> None:
        (self.root / "texts" / "hparams0.txt").write_text("\n".join(f"{k}: {v}" for k, v in sorted(values.items())))


def check(cfg: DictConfig) -> None:
    """Refuse, in one line (TrackingError), a logger that cannot be made, before a run writes
    anything: a name that leaves the run's log directory, or a class that cannot be imported."""
    node = cfg.get("logger")
    if node is None or node.get("_target_") is None:
        return
    name = node.get("exp_name")
    if name is not None and (str(name) in ("", ".", "..") or "/" in str(name) or "\\" in str(name)):
        raise TrackingError(f"logger.exp_name={name!r} is not allowed: a run's log is named, not placed; use a name "
                            "without '/' or '..' (null: the run directory's name)")
    from hydra.utils import get_class

    try:
        get_class(node._target_)
    except Exception as e:  # noqa: BLE001 - a missing tracking library, or a misspelt class
        cause = e
        while cause.__cause__ is not None:
            cause = cause.__cause__
        raise TrackingError(f"logger._target_={node._target_!r} cannot be imported ({type(cause).__name__}: "
                            f"{str(cause).splitlines()[0] if str(cause) else ''}); logger=tensorboard and logger=mlflow "
                            f"need the tracking extra ({EXTRA}); logger=csv needs nothing") from None


def make_logger(cfg: DictConfig, log_dir: Path, name: str):
    """The run's logger (None for logger=none). A `log_dir: null` is the run's own directory and an
    `exp_name: null` its name, so that runs of one sweep do not share a log."""
    node = cfg.get("logger")
    if node is None or node.get("_target_") is None:
        return None
    from hydra.utils import instantiate

    fill = {}
    if "log_dir" in node and node.log_dir is None:
        fill["log_dir"] = str(log_dir)
    if "exp_name" in node and node.exp_name is None:
        fill["exp_name"] = name
    try:
        logger = instantiate(node, **fill)
    except Exception as e:  # noqa: BLE001 - Hydra wraps the import error of a missing tracking library
        cause = e
        while cause.__cause__ is not None:
            cause = cause.__cause__
        if isinstance(cause, ImportError):
            raise TrackingError(f"logger._target_={node._target_!r} cannot be imported ({cause}); logger=tensorboard "
                                f"and logger=mlflow need the tracking extra ({EXTRA}); logger=csv needs nothing") from None
        raise TrackingError(f"logger could not be started: {type(cause).__name__}: {cause}") from None
    if type(logger).__name__ == "MLFlowLogger":
        import mlflow

        mlflow.set_tag("mlflow.runName", name)  # the run as the run directory names it
    return logger


def _scalar(value: Any) -> bool:
    return isinstance(value, (int, float, np.integer, np.floating)) and not isinstance(value, bool) \
        and np.isfinite(float(value))


def log_scalars(logger, values: dict, step: int, prefix: str) -> None:
    """The finite numbers of `values` as `<prefix>/<key>` at `step` (other values are skipped)."""
    if logger is None:
        return
    for key, value in values.items():
        if _scalar(value):
            logger.log_scalar(f"{prefix}/{key}", float(value), step=int(step))


def log_config(logger, cfg: DictConfig) -> None:
    """The run's config, flattened (`train.lr`, ...), as the logger's hyperparameters."""
    if logger is None:
        return
    from micropush.config import flatten

    tree = OmegaConf.to_container(cfg, resolve=True)
    flat = flatten({k: v for k, v in tree.items() if k not in ("hydra", "logger")})
    # every tracker takes numbers, strings and booleans; lists and None become their text
    logger.log_hparams({k: v if isinstance(v, (bool, int, float, str)) else str(v) for k, v in flat.items()})


def close(logger) -> None:
    """Flush and end the logger's run (MLflow's active run, TensorBoard's writer)."""
    if logger is None:
        return
    name = type(logger).__name__
    if name == "MLFlowLogger":
        import mlflow

        mlflow.end_run()
    elif name == "TensorboardLogger":
        logger.experiment.close()
