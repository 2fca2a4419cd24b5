"""Composing the project's Hydra config outside an entry point (tests, benchmarks, notebooks)."""

from __future__ import annotations

import re
from pathlib import Path

from omegaconf import DictConfig, OmegaConf, open_dict

from micropush.schema import TrainSchema, register

CONF_DIR = str(Path(__file__).resolve().parent.parent / "conf")


def compose_config(overrides: list[str] | tuple[str, ...] = ()) -> DictConfig:
    """The composed config of `python -m micropush.run <overrides>` (without Hydra's own node)."""
    from hydra import compose, initialize_config_dir

    register()
    with initialize_config_dir(config_dir=CONF_DIR, version_base="1.3"):
        return compose(config_name="config", overrides=list(overrides))


def compose_run(overrides: list[str] | tuple[str, ...] = ()) -> tuple[DictConfig, dict]:
    """The composed config of `python -m micropush.run <overrides>` and its group choices (Hydra's
    runtime.choices, in its order), for entries that label rows as a run does (the rig emulator)."""
    from hydra import compose, initialize_config_dir

    register()
    from hydra.core.hydra_config import HydraConfig

    with initialize_config_dir(config_dir=CONF_DIR, version_base="1.3"):
        cfg = compose(config_name="config", overrides=list(overrides), return_hydra_config=True)
    choices = dict(cfg.hydra.runtime.choices)
    hc = HydraConfig.instance()
    before = hc.cfg
    hc.set_config(cfg)  # for the ${hydra:...} values (train.dir), resolved now
    try:
        with open_dict(cfg):
            del cfg["hydra"]
        OmegaConf.resolve(cfg)
    finally:
        hc.cfg = before  # no Hydra job is running: leave no trace of one
    return cfg, choices


def train_config(preset: str = "sac", **values) -> TrainSchema:
    """The `train=<preset>` settings as a `TrainSchema`, with `values` replacing fields."""
    node = compose_config([f"train={preset}", "train.dir=runs/train/unnamed"]).train
    for k, v in values.items():
        node[k] = v
    return OmegaConf.to_object(node)


def one_line(e: BaseException) -> str:
    """Hydra's composition errors span several lines; keep the informative ones on one."""
    missing = re.search(r"Could not find '([^']+)'", str(e))
    options = getattr(e, "options", None)
    if missing and options is not None:
        group, _, option = missing.group(1).rpartition("/")
        return f"{group}={option} is not allowed: no such option (allowed: {', '.join(options)})"
    lines = [s.strip() for s in str(e).splitlines() if s.strip()]
    if e.__cause__ is not None:
        lines += [s.strip() for s in str(e.__cause__).splitlines() if s.strip()]
    skip = ("full_key", "object_type", "reference_type", "To append", "Available options")
    return " ".join(line for line in lines if not line.startswith(skip))
