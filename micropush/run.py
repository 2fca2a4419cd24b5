"""The command-line entry point: `python -m micropush.run [group=option ...] [key=value ...]`.

Composes the Hydra config, validates it against the schemas (one-line errors, nothing written),
builds the task and controller from their `_target_`s and, in `mode=eval`, rolls out
`eval.episodes` seeded episodes, writing `episodes.csv` and `trace.parquet` to the run directory;
in `mode=train` (controller=resrl) trains the residual policy with SAC into `train.dir`. A job
that fails leaves `error.txt` in its directory; in a multirun the other jobs go on.
"""

from __future__ import annotations

import json
import re
import sys
import traceback
from pathlib import Path

import hydra
import pandas as pd
from hydra.core.hydra_config import HydraConfig
from hydra.errors import InstantiationException
from hydra.types import RunMode
from omegaconf import DictConfig, OmegaConf
from tqdm import tqdm

from micropush.build import Builder
from micropush.evaluate import iter_episodes
from micropush.results import flatten, summary_table, write_atomic
from micropush.schema import ConfigError, register, validate
from micropush.sweep_report import SweepReport

CONF_DIR = str(Path(__file__).resolve().parent.parent / "conf")
GROUPS = ("simulator", "flow", "curve", "task", "controller", "eval", "train")

register()


def config_columns(cfg: DictConfig, choices: dict) -> dict:
    """The columns every result row carries: the group choices, then every config value."""
    cols = {g: choices.get(g) for g in GROUPS}
    tree = OmegaConf.to_container(cfg, resolve=True)
    cols.update(flatten({k: v for k, v in tree.items() if k != "hydra"}))
    return cols


def evaluate(cfg: DictConfig, out_dir: Path, choices: dict) -> pd.DataFrame:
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


def fail(message: str) -> None:
    """Print the one-line error and exit 2 (the message also goes to a job's error.txt)."""
    print(f"micropush: error: {message}", file=sys.stderr)
    exit_ = SystemExit(2)
    exit_.micropush_message = f"micropush: error: {message}\n"
    raise exit_


@hydra.main(version_base="1.3", config_path="../conf", config_name="config")
def main(cfg: DictConfig) -> None:
    hc = HydraConfig.get()
    out_dir = Path(hc.runtime.output_dir)
    try:
        run_job(cfg, out_dir, dict(hc.runtime.choices))
    except BaseException as e:
        if isinstance(e, KeyboardInterrupt) or (isinstance(e, SystemExit) and e.code in (0, None)):
            raise
        # a failed job leaves its reason beside its config; in a sweep the other jobs go on
        out_dir.mkdir(parents=True, exist_ok=True)
        (out_dir / "error.txt").write_text(getattr(e, "micropush_message", None) or traceback.format_exc())
        if hc.mode != RunMode.MULTIRUN:
            raise
        if not isinstance(e, SystemExit):
            print(f"micropush: error: job {hc.job.num} failed: {type(e).__name__}: {e} (see {out_dir / 'error.txt'})",
                  file=sys.stderr)


def run_job(cfg: DictConfig, out_dir: Path, choices: dict) -> None:
    try:
        validate(cfg)
    except ConfigError as e:
        fail(str(e))
    if cfg.mode == "eval":
        try:
            Builder(cfg)()  # surfaces a bad controller or policy before any episode runs
        except InstantiationException as e:
            cause = e.__cause__ if e.__cause__ is not None else e
            if isinstance(cause, (FileNotFoundError, ValueError)):
                fail(str(cause).strip('"'))
            raise
        episodes = evaluate(cfg, out_dir, choices)
        table = summary_table(episodes, ["controller", "curve", "flow"])
        print(table.to_string(float_format=lambda x: f"{x:.3f}"))
        print(f"wrote {out_dir / 'episodes.csv'}")
    elif cfg.mode == "train":
        train(cfg, out_dir, choices)
    else:
        fail(f"mode={cfg.mode!r} is not allowed: must be one of eval, train")


def train(cfg: DictConfig, out_dir: Path, choices: dict) -> None:
    """SAC for the residual of controller=resrl; writes eval.csv, checkpoint/ and policy.pt to train.dir."""
    from micropush.learn import checkpoint

    if choices.get("controller") != "resrl":
        fail(f"mode=train needs controller=resrl, not controller={choices.get('controller')}")
    out = Path(cfg.train.dir)
    if (out / "checkpoint").exists() and not cfg.train.resume:
        fail(f"train.dir={str(out)!r} already holds a checkpoint: pass train.resume=true to continue it, or set another train.dir")
    try:
        with checkpoint.exclusive(out):
            _train(cfg, out, out_dir, choices)
    except checkpoint.InUseError as e:
        fail(str(e))


def _train(cfg: DictConfig, out: Path, out_dir: Path, choices: dict) -> None:
    import subprocess

    from hydra.utils import instantiate

    from micropush.build import build_task
    from micropush.learn.env import ResidualPushEnv
    from micropush.learn.sac import SACConfig, SACTrainer

    alpha = cfg.controller.alpha
    env = ResidualPushEnv(build_task(cfg, randomize=True), instantiate(cfg.controller.mpc), alpha)
    eval_env = ResidualPushEnv(build_task(cfg, randomize=False), instantiate(cfg.controller.mpc), alpha)
    sac_cfg = SACConfig(**{k: v for k, v in OmegaConf.to_container(cfg.train, resolve=True).items()
                           if k not in ("dir", "final_eval")})
    try:
        commit = subprocess.run(["git", "rev-parse", "HEAD"], capture_output=True, text=True, cwd=CONF_DIR).stdout.strip()
        dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"], capture_output=True, text=True,
                               cwd=CONF_DIR).stdout.strip()
        commit += "-dirty" if commit and dirty else ""
    except OSError:
        commit = ""
    meta = {"config": OmegaConf.to_container(cfg, resolve=True), "choices": choices, "commit": commit,
            "command": "python -m micropush.run " + " ".join(sys.argv[1:])}
    final = SACTrainer(env, eval_env, sac_cfg, out, meta).train()
    print(f"final evaluation: {final}")
    print(f"wrote {out / 'policy.pt'} and {out / 'eval.csv'}")
    if cfg.train.final_eval:
        # the trained policy on the test seeds, through the same path as mode=eval
        cfg.controller.policy = str((out / "policy.pt").resolve())
        episodes = evaluate(cfg, out_dir, choices)
        table = summary_table(episodes, ["controller", "curve", "flow"])
        print(table.to_string(float_format=lambda x: f"{x:.3f}"))
        # the test-seed result travels with the policy, beside the last training evaluation
        sidecar_path = out / "policy.json"
        sidecar = json.loads(sidecar_path.read_text())
        sidecar["test_eval"] = {"seeds": [int(s) for s in episodes.seed],
                                **{k: (None if pd.isna(v) else float(v)) for k, v in table.iloc[0].items()}}
        tmp = sidecar_path.with_suffix(".json.tmp")
        tmp.write_text(json.dumps(sidecar, indent=2, default=str))
        tmp.replace(sidecar_path)


def _one_line(e: BaseException) -> str:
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


def precheck(args: list[str]) -> None:
    """Compose and validate before Hydra starts, so bad input fails in one line with no output dir.

    Sweep overrides (a,b or ranges) are checked value by value against the other overrides.
    """
    from hydra import compose, initialize_config_dir
    from hydra.core.override_parser.overrides_parser import OverridesParser

    inspecting = ("--cfg", "-c", "--config", "-cn", "-cp", "-cd", "--package", "-p", "--info", "-i", "--help", "-h",
                  "--hydra-help", "--shell-completion", "-sc", "--experimental-rerun", "--resolve")
    if any(a.split("=")[0] in inspecting or a.startswith("--config") for a in args):
        return  # Hydra's own inspection flags: let Hydra answer
    plain = [a for a in args if not a.startswith("-")]
    try:
        parsed = OverridesParser.create().parse_overrides(plain)
    except Exception as e:  # noqa: BLE001 - any parse error becomes the one-line message
        fail(_one_line(e))
    fixed = [o.input_line for o in parsed if not o.is_sweep_override() and not o.key_or_group.startswith("hydra")]
    variants = [fixed]
    for o in parsed:
        if o.is_sweep_override() and not o.key_or_group.startswith("hydra"):
            variants += [fixed + [f"{o.get_key_element()}={v}"] for v in o.sweep_string_iterator()]
    with initialize_config_dir(config_dir=CONF_DIR, version_base="1.3"):
        for overrides in variants:
            try:
                cfg = compose(config_name="config", overrides=overrides)
            except Exception as e:  # noqa: BLE001
                fail(_one_line(e))
            try:
                validate(cfg)
            except ConfigError as e:
                fail(str(e))
            except Exception as e:  # noqa: BLE001 - e.g. an interpolation or type error on access
                fail(_one_line(e))


def cli() -> None:
    precheck(sys.argv[1:])
    main()
    if SweepReport.failed:
        sys.exit(1)


if __name__ == "__main__":
    cli()
