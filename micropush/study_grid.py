"""The grid an experiment declares (conf/experiment/<name>.yaml: its sweeper's params), and whether
a run's overrides stay on it.

A study's published rows change only from a sweep of its own grid: `micropush.run
experiment=<name>` with any other setting (a flow scale, fewer episodes, another controller)
sends its jobs to a directory of their own, `<the study's sweep dir>+<hash of those settings>`,
and `python -m analysis <study> publish` refuses a job that is off the grid, naming the setting.
Keys that change no result (NEUTRAL) are on every grid.
"""

from __future__ import annotations

import fnmatch
import hashlib
from functools import lru_cache
from pathlib import Path

from omegaconf import OmegaConf

from micropush.config import CONF_DIR

# keys that change what is printed or where, never a row: on every grid
NEUTRAL = ("eval.progress", "eval.resume", "train.resume", "logger", "experiment")


def _parse(lines: list[str]):
    from hydra.core.override_parser.overrides_parser import OverridesParser

    return OverridesParser.create().parse_overrides(lines)


def _key(override) -> str:
    return override.get_key_element().lstrip("+~")


@lru_cache(maxsize=None)
def _hydra_node(experiment: str):
    """The experiment's composed `hydra` node (its defaults included: an experiment built on
    another's sweep, as calibration_mpc_tuning on mpc_tuning)."""
    from hydra import compose, initialize_config_dir
    from hydra.core.global_hydra import GlobalHydra

    overrides = [f"experiment={experiment}"]
    if GlobalHydra.instance().is_initialized():  # inside a Hydra app: its own loader composes
        cfg = compose(config_name="config", overrides=overrides, return_hydra_config=True)
    else:
        with initialize_config_dir(config_dir=CONF_DIR, version_base="1.3"):
            cfg = compose(config_name="config", overrides=overrides, return_hydra_config=True)
    params = cfg.hydra.sweeper.get("params")
    return (OmegaConf.to_container(params) if params else {}), str(cfg.hydra.sweep.dir)


@lru_cache(maxsize=None)
def grid(experiment: str) -> dict[str, tuple[str, ...] | None]:
    """Each key the experiment sweeps -> the values it sweeps (a group's glob resolved against the
    group's options), or None where any value is on the grid (an Optuna interval)."""
    params = _hydra_node(experiment)[0]
    out: dict[str, tuple[str, ...] | None] = {}
    for key, spec in params.items():
        name = key.lstrip("+~")
        text = str(spec).strip()
        if text.startswith("glob("):
            patterns = [p.strip() for p in text[len("glob("):-1].split(",")]
            options = sorted(f.stem for f in (Path(CONF_DIR) / name).glob("*.yaml"))
            out[name] = tuple(o for o in options if any(fnmatch.fnmatch(o, p) for p in patterns))
        elif "interval(" in text:  # an Optuna range: any value in it
            out[name] = None
        else:
            (o,) = _parse([f"{name}={text}"])
            out[name] = tuple(str(v) for v in o.sweep_string_iterator()) if o.is_sweep_override() else (str(o.value()),)
    return out


def sweep_dir(experiment: str) -> str:
    """Where the experiment's sweep writes (its hydra.sweep.dir)."""
    return _hydra_node(experiment)[1]


def experiments_writing(directory: str) -> list[str]:
    """The experiments whose sweep writes into `directory`."""
    target = Path(directory).resolve()
    return sorted(f.stem for f in (Path(CONF_DIR) / "experiment").glob("*.yaml")
                  if Path(sweep_dir(f.stem)).resolve() == target)


def off_grid(experiment: str, overrides: list[str]) -> list[str]:
    """The overrides (as given) that leave the experiment's grid: a key it does not sweep (and
    that changes rows: not NEUTRAL, not hydra.*), or a value of a swept key it does not sweep."""
    on = grid(experiment)
    off = []
    for o in _parse([line for line in overrides if line]):
        key = _key(o)
        if key.startswith("hydra") or key in NEUTRAL:
            continue
        if key not in on:
            off.append(o.input_line)
            continue
        allowed = on[key]
        values = [str(v) for v in o.sweep_string_iterator()] if o.is_sweep_override() else [str(o.value())]
        if allowed is not None and any(v not in allowed for v in values):
            off.append(o.input_line)
    return off


def own_dir(experiment: str, off: list[str]) -> str:
    """The directory of a run of `experiment` with the off-grid settings `off`: beside the study's,
    named by a hash of those settings (so the same settings resume in the same place)."""
    digest = hashlib.sha256("\n".join(sorted(off)).encode()).hexdigest()[:10]
    return f"{sweep_dir(experiment)}+{digest}"


def missing_jobs(experiment: str, jobs: list[list[str]]) -> list[str]:
    """The grid's combinations (over its keys with listed values) that none of `jobs` (each its
    overrides) ran, each as 'key=value key=value'."""
    from itertools import product

    listed = {k: v for k, v in grid(experiment).items() if v is not None}
    if not listed:
        return []
    seen = set()
    for overrides in jobs:
        values = {_key(o): str(o.value()) for o in _parse(overrides) if not o.is_sweep_override()}
        seen.add(tuple(values.get(k) for k in listed))
    return [" ".join(f"{k}={v}" for k, v in zip(listed, combo)) for combo in product(*listed.values())
            if combo not in seen]
