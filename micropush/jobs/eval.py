"""The evaluation job of `python -m micropush.run` (mode=eval): seeded episodes of a composed
config into `episodes.csv` and `trace.parquet`, every row carrying the config's columns."""

from __future__ import annotations

import signal
import sys
import time
from pathlib import Path

import pandas as pd
from omegaconf import DictConfig, OmegaConf
from tqdm import tqdm

from micropush.atomic import write_atomic
from micropush.build import Builder
from micropush.config import flatten
from micropush.resume_store import ResumeStore, config_key
from micropush.rollout import iter_episodes
from micropush.sweep_report import in_multirun
from micropush.task.metrics import objective  # noqa: F401  (the sweeper's score, imported from here by the entry point)


def config_columns(cfg: DictConfig, choices: dict) -> dict:
    """The columns every result row carries: the group choices, then every config value (but
    eval.resume and logger, which say how the run was started and reported, not what it computed)."""
    # every config group the run chose (Hydra's own hydra/* aside), in the defaults list's order;
    # not the logger, which says where the numbers were mirrored, not what was computed
    cols = {g: c for g, c in reversed(list(choices.items())) if "/" not in g and g != "logger"}
    tree = OmegaConf.to_container(cfg, resolve=True)
    cols.update(flatten({k: v for k, v in tree.items() if k != "hydra"}))
    cols.pop("eval.resume", None)
    for key in [k for k in cols if k.startswith("logger.") or k == "logger"]:
        cols.pop(key)  # where the numbers are mirrored is not what the run computed
    for key in [k for k in cols if k.startswith(("variant.", "contender.", "perception."))]:
        cols.pop(key)  # a variant's or contender's name and description: its choice column names it
    if cols.get("controller.policy"):
        from micropush.control.policy_file import policy_columns  # torch: only where a policy runs

        cols.update(policy_columns(str(cols["controller.policy"])))
    return cols


class Interrupted(SystemExit):
    """Ctrl-C or SIGTERM during an evaluation, after its one line: what it finished is kept."""


def _terminate(signum, frame):  # SIGTERM as Ctrl-C, so that one handler keeps what is finished
    raise KeyboardInterrupt


def evaluate(cfg: DictConfig, out_dir: Path, choices: dict, accepted=None) -> pd.DataFrame:
    """Roll out `eval.episodes` seeded episodes; write episodes.csv (and trace.parquet) atomically.

    Each finished episode is kept as it arrives (micropush.resume_store). A Ctrl-C or SIGTERM writes
    the episodes finished so far, marks the run incomplete (status.json) and exits in one line;
    the same command with eval.resume=true in the same directory runs only the missing seeds and
    writes what an uninterrupted run would have. With eval.resume=true a complete run of the same
    config is kept as it is (a rerun sweep skips its finished jobs)."""
    seeds = [cfg.eval.seed + i for i in range(cfg.eval.episodes)]
    columns = config_columns(cfg, choices)
    store = ResumeStore(out_dir, config_key(columns), len(seeds))
    if cfg.eval.resume and store.finished(seeds):
        print(f"complete already (eval.resume=true): kept {out_dir / 'episodes.csv'}")
        return pd.read_csv(out_dir / "episodes.csv")
    done = set(store.start(cfg.eval.resume, seeds))
    if accepted is not None:
        accepted()
    todo = [s for s in seeds if s not in done]
    label = f"{choices.get('controller')} on {choices.get('curve')}"
    # in a multirun the sweep prints the progress (micropush.sweep_report): parallel bars would garble
    quiet = not cfg.eval.progress or in_multirun()
    bar = tqdm(total=len(seeds), initial=len(seeds) - len(todo), desc=label,
               unit="ep", file=sys.stderr,
               disable=True if quiet else None)  # None: no bar where stderr is not a terminal (logs)
    try:
        previous = signal.signal(signal.SIGTERM, _terminate)
    except ValueError:  # not the main thread: SIGTERM keeps its default
        previous = None
    # where stderr is no terminal (a pipe, a log file) the bar is off: a line every 10% instead
    lines = not quiet and bar.disable and not sys.stderr.isatty()
    every, start, n = max(1, len(seeds) // 10), time.perf_counter(), len(seeds) - len(todo)
    try:
        frames = str(out_dir / "frames") if cfg.get("sensing", {}).get("save_frames") else None
        for row, trace in iter_episodes(Builder(cfg), todo, cfg.eval.workers, cfg.eval.trace, frames):
            store.add(row, pd.DataFrame(trace) if trace is not None else None)
            bar.update(1)
            n += 1
            if lines and (n % every == 0 or n == len(seeds)):
                print(f"{label}: {n}/{len(seeds)} episodes, {time.perf_counter() - start:.0f} s", file=sys.stderr, flush=True)
    except KeyboardInterrupt:
        bar.close()
        n = write_results(store, seeds, columns, choices, out_dir)
        print(f"micropush: interrupted: kept {n} of {len(seeds)} episodes in {out_dir / 'episodes.csv'} (marked "
              f"incomplete in status.json); to finish, rerun with eval.resume=true hydra.run.dir={out_dir}", file=sys.stderr)
        raise Interrupted(130) from None
    finally:
        if previous is not None:
            signal.signal(signal.SIGTERM, previous)
    bar.close()
    write_results(store, seeds, columns, choices, out_dir)
    return pd.read_csv(out_dir / "episodes.csv")


def write_results(store: ResumeStore, seeds: list[int], columns: dict, choices: dict, out_dir: Path) -> int:
    """episodes.csv (and trace.parquet) from the finished episodes, in seed order; the status says
    whether every seed is in. Returns the number of episodes written."""
    by_seed = {r["seed"]: r for r in store.rows()}
    finished = [s for s in seeds if s in by_seed]
    episodes = pd.DataFrame([{**columns, "episode": seeds.index(s), **by_seed[s]} for s in finished])
    write_atomic(episodes, out_dir / "episodes.csv")
    traces = store.traces(finished)
    if traces:
        trace_df = pd.concat(traces, ignore_index=True)
        for g in ("controller", "curve", "flow"):
            trace_df.insert(0, g, choices.get(g))
        write_atomic(trace_df, out_dir / "trace.parquet")
    store.finish(len(finished), complete=len(finished) == len(seeds))
    return len(finished)


def group_defaults(group: str, option: str) -> dict:
    """What a run of `group=option` has before any override: the option composed alone (its own
    defaults list and schema included), resolved."""
    from hydra import compose
    from hydra.core.global_hydra import GlobalHydra

    from micropush.config import compose_config

    overrides = [f"{group}={option}"]
    # inside a Hydra job the global config loader composes, on the run's search path (a user's own
    # group option, hydra.searchpath=[file://DIR]); outside one, micropush.config does
    if GlobalHydra.instance().is_initialized():
        from hydra.core.hydra_config import HydraConfig

        path = list(HydraConfig.get().searchpath) if HydraConfig.initialized() else []
        cfg = compose(config_name="config", overrides=overrides + ([f"hydra.searchpath=[{','.join(path)}]"] if path else []))
    else:
        cfg = compose_config(overrides)
    return OmegaConf.to_container(cfg[group], resolve=True)


def non_defaults(cfg: DictConfig, choices: dict) -> str:
    """The physics, flow and nominal-model values that differ from their group file's, as
    'key=value' (so a run's one-line summary names a changed plant, e.g. flow.u_max=21.6)."""
    out = []
    for group in ("simulator", "flow"):
        ref = group_defaults(group, choices.get(group) or "default")
        now = OmegaConf.to_container(cfg[group], resolve=True)
        out += [f"{group}.{k}={v}" for k, v in now.items() if k != "_target_" and ref.get(k) != v]
    if "model" in cfg.controller:
        model = OmegaConf.to_container(cfg.controller.model, resolve=True)
        out += [f"controller.model.{k}={v}" for k, v in model.items() if v is not None]
    return " ".join(out)
