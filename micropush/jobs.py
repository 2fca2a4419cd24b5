"""The evaluation job of `python -m micropush.run` (mode=eval): seeded episodes of a composed
config into `episodes.csv` and `trace.parquet`, every row carrying the config's columns."""

from __future__ import annotations

import sys
from pathlib import Path

import pandas as pd
from omegaconf import DictConfig, OmegaConf
from tqdm import tqdm

from micropush.build import Builder
from micropush.control.policy_file import policy_columns
from micropush.evaluate import iter_episodes
from micropush.results import flatten, write_atomic

GROUPS = ("simulator", "flow", "curve", "task", "controller", "eval", "train", "stress", "variant", "contender")


def config_columns(cfg: DictConfig, choices: dict) -> dict:
    """The columns every result row carries: the group choices, then every config value."""
    cols = {g: choices.get(g) for g in GROUPS}
    tree = OmegaConf.to_container(cfg, resolve=True)
    cols.update(flatten({k: v for k, v in tree.items() if k != "hydra"}))
    if cols.get("controller.policy"):
        cols.update(policy_columns(str(cols["controller.policy"])))
    return cols


def evaluate(cfg: DictConfig, out_dir: Path, choices: dict) -> pd.DataFrame:
    """Roll out `eval.episodes` seeded episodes; write episodes.csv (and trace.parquet) atomically."""
    seeds = [cfg.eval.seed + i for i in range(cfg.eval.episodes)]
    rows, traces = [], []
    bar = tqdm(total=len(seeds), desc=f"{choices.get('controller')} on {choices.get('curve')}",
               unit="ep", file=sys.stderr,
               disable=None if cfg.eval.progress else True)  # None: no bar where stderr is not a terminal (logs)
    for row, trace in iter_episodes(Builder(cfg), seeds, cfg.eval.workers, cfg.eval.trace):
        rows.append(row)
        if trace is not None:
            traces.append(pd.DataFrame(trace))
        bar.update(1)
        bar.set_postfix(success=f"{sum(r['success'] for r in rows)}/{len(rows)}")
    bar.close()
    columns = config_columns(cfg, choices)
    episodes = pd.DataFrame([{**columns, "episode": i, **r} for i, r in enumerate(rows)])
    write_atomic(episodes, out_dir / "episodes.csv")
    if traces:
        trace_df = pd.concat(traces, ignore_index=True)
        for g in ("controller", "curve", "flow"):
            trace_df.insert(0, g, choices.get(g))
        write_atomic(trace_df, out_dir / "trace.parquet")
    return episodes


def group_file_values(group: str, option: str) -> dict:
    """The values an option's YAML file sets (its sibling options in `defaults` first), unresolved:
    what a run of that option has before any override."""
    from micropush.config import CONF_DIR

    raw = OmegaConf.to_container(OmegaConf.load(Path(CONF_DIR) / group / f"{option}.yaml"))
    values: dict = {}
    for entry in raw.pop("defaults", []):
        if isinstance(entry, str) and not entry.startswith("/") and entry != "_self_":
            values.update(group_file_values(group, entry))
    values.update(raw)
    return values


def non_defaults(cfg: DictConfig, choices: dict) -> str:
    """The physics, flow and nominal-model values that differ from their group file's, as
    'key=value' (so a run's one-line summary names a changed plant, e.g. flow.u_max=21.6)."""
    out = []
    for group in ("simulator", "flow"):
        ref = group_file_values(group, choices.get(group) or "default")
        now = OmegaConf.to_container(cfg[group], resolve=True)
        out += [f"{group}.{k}={v}" for k, v in now.items() if k != "_target_" and ref.get(k) != v]
    if "model" in cfg.controller:
        model = OmegaConf.to_container(cfg.controller.model, resolve=True)
        out += [f"controller.model.{k}={v}" for k, v in model.items() if v is not None]
    return " ".join(out)
