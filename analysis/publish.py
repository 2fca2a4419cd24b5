"""Copy a study's tidy results from its run directories into analysis/results/<study>/, the
committed place every table and figure is drawn from (so a fresh clone redraws them all).

    python -m analysis.publish main_table runs/main_table            [--trace-seeds 0]
    python -m analysis.publish alpha_sweep runs/alpha_sweep
    python -m analysis.publish training runs/train                     (each training's eval.csv)
    python -m analysis.publish stress_training runs/train              (those of train dirs stress_*)
    python -m analysis.publish stress_eval runs/stress_eval --format parquet --keep contender
                                       (the published rows of contenders not rerun here stay)
    python -m analysis.publish gating runs/gating --trace-seeds '' --format parquet --phases
                                       (each episode row gets its trace's phase columns)

Writes, per study: episodes.csv or, with --format parquet, episodes.parquet (every episode row, the config columns included, in a stable
order), failed.csv (the jobs that left an error.txt), and for an evaluation study trace.parquet
holding only the seeds the figures draw. `training` copies each train.dir's eval.csv, validation.csv
and validation_reference.csv to training/<train dir name>/. Files are written
atomically; a rerun with the same runs writes the same bytes.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import pandas as pd

from analysis.collect import RESULTS, TRAINING_LOGS, collect, failed_jobs, write_manifest, write_training_manifest
from micropush.atomic import write_atomic

ORDER = ["controller", "curve", "controller.alpha", "train.seed", "seed"]


def stable(df: pd.DataFrame) -> pd.DataFrame:
    """Rows in an order that does not depend on the job numbering or the file system."""
    keys = [k for k in ORDER if k in df]
    return df.sort_values(keys, kind="stable").reset_index(drop=True)


def keep_committed(episodes: pd.DataFrame, committed: pd.DataFrame | None, column: str) -> tuple[pd.DataFrame, list]:
    """`episodes` plus the committed rows whose `column` value (e.g. a contender; several columns
    comma-separated: their combination, e.g. a training's alpha, protocol and seed) has no row in
    `episodes`: what this machine cannot rerun (a policy that is not here) stays published, while
    every value that was rerun is replaced whole. Returns the rows and the kept values."""
    columns = column.split(",")
    if committed is None or any(c not in committed for c in columns):
        return episodes, []
    missing = [c for c in columns if c not in episodes]
    if missing:
        raise SystemExit(f"--keep {column}: the new rows have no column {missing[0]!r}")

    def key(df):
        return pd.Series(list(zip(*(df[c].astype(str) for c in columns))), index=df.index)

    kept = sorted(set(key(committed)) - set(key(episodes)))
    if not kept:
        return episodes, []
    rows = committed[key(committed).isin(kept)]
    kept = [k[0] if len(columns) == 1 else ",".join(k) for k in kept]
    return stable(pd.concat([episodes, rows], ignore_index=True)), kept


def check_grid(study: str, roots: list[str], whole: bool, experiments: list[str] | None = None) -> None:
    """Refuse, in one line, rows that are not a sweep of the study's own grid (micropush.study_grid):
    a job run as no experiment, as another study's, or with a setting off the grid; with `whole`,
    also a sweep that lacks some of the grid's jobs (publishing replaces every published row).
    `experiments`: those the jobs may have run (None: those whose sweep dir is the root)."""
    from omegaconf import OmegaConf

    from micropush import study_grid

    for root in roots:
        allowed = experiments if experiments is not None else study_grid.experiments_writing(root)
        jobs: dict[str, list[list[str]]] = {}
        unrecorded = 0
        for job in sorted({f.parent for pattern in ("episodes.csv", "episodes.parquet", "error.txt")
                           for f in Path(root).rglob(pattern)}):
            record = job / ".hydra" / "overrides.yaml"
            if not record.exists():
                if (job / "error.txt").exists():
                    unrecorded += 1  # refused before it was accepted: failed.csv names it
                    continue
                raise SystemExit(f"{job}: its rows have no .hydra/overrides.yaml, so nothing says they are a sweep of the "
                                 f"{study} study's grid; publish takes the jobs of `python -m analysis {study} run`")
            overrides = [str(o) for o in OmegaConf.load(record)]
            experiment = next((o.split("=", 1)[1] for o in overrides if o.split("=", 1)[0].lstrip("+") == "experiment"), None)
            if experiment not in allowed:
                raise SystemExit(f"{job}: it ran {'experiment=' + experiment if experiment else 'no experiment'}, not the "
                                 f"{study} study's ({', '.join(allowed) or 'none'}); publish refuses it")
            off = study_grid.off_grid(experiment, overrides)
            if off:
                raise SystemExit(f"{job}: {off[0]} is off the grid of experiment={experiment} "
                                 f"({', '.join(study_grid.grid(experiment))}); publish takes only a sweep of the study's grid")
            jobs.setdefault(experiment, []).append(overrides)
        if whole:
            for experiment, ran in jobs.items():
                missing = study_grid.missing_jobs(experiment, ran)
                if len(missing) > unrecorded:
                    raise SystemExit(f"{root}: {len(missing)} of the grid's jobs of experiment={experiment} have not run "
                                     f"(e.g. {missing[0]}); publish replaces every published row, so it takes a whole "
                                     f"sweep (python -m analysis {study} run)")


def publish_eval(study: str, roots: list[str], trace_seeds: list[int], out: Path = RESULTS,
                 fmt: str = "csv", keep: str | None = None, phases: bool = False, grid: bool = True,
                 experiments: list[str] | None = None) -> list[Path]:
    """Publish the rows under `roots` into out/<study>; `grid`: refuse rows that are not a sweep
    of the study's own grid (check_grid, `experiments` the ones it may have run)."""
    dest = out / study
    if grid:
        check_grid(study, roots, keep is None, experiments)
    episodes = collect(*roots)
    if phases:  # each run's per-phase columns, from its own trace (analysis.gating)
        from analysis.gating import with_phases

        episodes = pd.concat([with_phases(runs, Path(run_dir)) for run_dir, runs in episodes.groupby("run_dir", sort=True)],
                             ignore_index=True)
    episodes = stable(episodes.drop(columns=["run_dir"]))
    if keep:
        published = collect(dest).drop(columns=["run_dir"]) if any(dest.glob("episodes.*")) else None
        episodes, kept = keep_committed(episodes, published, keep)
        for value in kept:
            print(f"kept the committed rows of {keep}={value}: it has none under {', '.join(map(str, roots))}")
    for stale in ("episodes.csv", "episodes.parquet"):  # one episode file per study
        (dest / stale).unlink(missing_ok=True)
    written = [write_atomic(episodes, dest / f"episodes.{fmt}")]
    written.append(write_manifest(written[0], study, len(episodes)))
    written.append(write_atomic(failed_jobs(roots), dest / "failed.csv"))
    frames = [pd.read_parquet(f) for root in roots for f in sorted(Path(root).rglob("trace.parquet"))]
    if frames and trace_seeds:
        trace = pd.concat(frames, ignore_index=True)
        trace = trace[trace.seed.isin(trace_seeds)]
        trace = trace.sort_values(["controller", "curve", "seed", "step"], kind="stable").reset_index(drop=True)
        written.append(write_atomic(trace, dest / "trace.parquet"))
    return written


def publish_training(roots: list[str], out: Path = RESULTS, study: str = "training", pattern: str = "*") -> list[Path]:
    written = []
    for root in roots:
        for log in sorted(Path(root).rglob("eval.csv")):
            if Path(log.parent.name).match(pattern):
                # the log, the validation's episodes and the MPC alone on the same episodes
                for name in TRAINING_LOGS:
                    if log.with_name(name).exists():
                        written.append(write_atomic(pd.read_csv(log.with_name(name)), out / study / log.parent.name / name))
                written.append(write_training_manifest(out / study / log.parent.name, study))
    if not written:
        raise SystemExit(f"no eval.csv of a {pattern} train dir under {', '.join(roots)}")
    return written


def main(argv: list[str] | None = None) -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("study", help="main_table, alpha_sweep, robustness, ... or training")
    p.add_argument("roots", nargs="+", help="the study's run or sweep directories")
    p.add_argument("--trace-seeds", default="0", help="seeds whose per-step traces are kept (comma-separated; '' for none)")
    p.add_argument("--out", type=Path, default=RESULTS)
    p.add_argument("--format", choices=("csv", "parquet"), default="csv",
                   help="of episodes (parquet for large grids: every row repeats the config columns)")
    p.add_argument("--keep", metavar="COLUMN",
                   help="keep the already published rows of every value of COLUMN (e.g. contender; several comma-separated: "
                        "their combination) that has no row in the new runs")
    p.add_argument("--pattern", default="*", help="training: only the train dirs whose name matches (e.g. 'resrl_clover_a*')")
    p.add_argument("--phases", action="store_true",
                   help="join each episode row with its trace's per-phase steps and residual magnitudes (analysis.gating)")
    args = p.parse_args(argv)
    if args.study == "training":
        written = publish_training(args.roots, args.out, pattern=args.pattern)
    elif args.study == "stress_training":
        written = publish_training(args.roots, args.out, "stress_training", "stress_*")
    else:
        seeds = [int(s) for s in args.trace_seeds.split(",") if s.strip()]
        written = publish_eval(args.study, args.roots, seeds, args.out, args.format, args.keep, args.phases)
    for path in written:
        print(f"wrote {path} ({path.stat().st_size / 1024:.0f} KB)")


if __name__ == "__main__":
    main()
