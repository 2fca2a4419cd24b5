"""`python -m analysis <study|all> <run|publish|tables|figures>`: each stage of each study of
analysis.studies (`python -m analysis list` names them)."""

from __future__ import annotations

import argparse
import os
import platform
import sys
from pathlib import Path

from analysis.collect import RESULTS
from analysis.studies import STUDIES
from analysis.study import run_module

STAGES = ("run", "publish", "tables", "figures")


def fail(message: str) -> None:
    print(f"micropush: error: {message}", file=sys.stderr)
    raise SystemExit(2)


def publish(study) -> None:
    """The study's rows (and its trainings' logs) into analysis/results, as the study says."""
    from analysis import publish as publisher

    how = study.publish
    if study.sweep is not None:
        experiments = [study.runs] if study.runs else None  # None: each experiment whose sweep is study.sweep
        for path in publisher.publish_eval(study.results or study.name, [study.sweep], list(how.trace_seeds), RESULTS,
                                           how.format, how.keep, how.phases, experiments=experiments):
            print(f"wrote {path} ({path.stat().st_size / 1024:.0f} KB)")
    if study.trainings is not None:
        subdir, pattern = study.trainings
        if any(Path("runs/train").glob(f"{pattern}/eval.csv")):
            for path in publisher.publish_training(["runs/train"], RESULTS, subdir, pattern):
                print(f"wrote {path}")
        else:
            print(f"no training logs runs/train/{pattern}/eval.csv here: {RESULTS / subdir} left as it is")


def run(study, overrides: list[str]) -> int:
    """The study's experiment (or its own steps), its `after` step, then its rows published; the
    exit status of the first step that failed, or 0 where the study publishes what arrived despite
    failed jobs (named by the sweep)."""
    if study.steps is not None:
        if overrides:
            fail(f"{study.name} takes no overrides (its steps are fixed): {' '.join(overrides)}")
        rc = study.steps()
    else:
        env = dict(os.environ)
        if study.blas_pin and platform.machine() == "x86_64":
            # the published rows were computed with these kernels: rerun rows are bit-identical to them
            env.setdefault("OPENBLAS_CORETYPE", "Haswell")
        rc = run_module("micropush.run", f"experiment={study.runs}", *overrides, env=env)
    if rc != 0 and not study.failed_jobs_ok:
        return rc
    if study.after is not None and (rc := study.after()) != 0:
        return rc
    if study.publishes:
        publish(study)
    return 0


def main(argv: list[str] | None = None) -> None:
    p = argparse.ArgumentParser(prog="python -m analysis", description=__doc__)
    p.add_argument("study", help=f"one of {', '.join(STUDIES)}; 'all' (tables, figures); 'list'")
    p.add_argument("stage", nargs="?", choices=STAGES)
    p.add_argument("overrides", nargs="*", help="run: Hydra overrides for the experiment")
    p.add_argument("--out", type=Path, help="tables / figures: where to write (default tables/, figures/)")
    args = p.parse_args(argv)
    if args.study == "list":
        for s in STUDIES.values():
            stages = [st for st, ok in (("run", s.runnable), ("publish", s.publishes), ("tables", s.tables),
                                        ("figures", s.figures)) if ok]
            print(f"{s.name:22s} {s.about} [{', '.join(stages)}]")
        return
    if args.stage is None:
        fail("give a stage: run, publish, tables or figures")
    if args.study == "all":
        if args.stage not in ("tables", "figures"):
            fail(f"all {args.stage} is not allowed: 'all' draws tables or figures; run each study by name")
        studies = list(STUDIES.values())
    elif args.study in STUDIES:
        studies = [STUDIES[args.study]]
    else:
        fail(f"study {args.study!r} is not allowed: one of {', '.join(STUDIES)}, all, list")
    if args.overrides and args.stage != "run":
        fail(f"overrides are for the run stage, not {args.stage}: {' '.join(args.overrides)}")
    for study in studies:
        if args.stage == "run" and not study.runnable:
            fail(f"{study.name} has no experiment to run")
        if args.stage == "publish" and not study.publishes:
            fail(f"{study.name} has no rows to publish")
        if args.stage == "run":
            raise SystemExit(run(study, args.overrides))
        if args.stage == "publish":
            publish(study)
            continue
        draw = getattr(study, args.stage)
        if draw is None:
            continue
        missing = [n for n in (study.name, *study.needs) if STUDIES[n].sweep and not (RESULTS / n).exists()]
        if missing:
            print(f"no {RESULTS / missing[0]} yet (python -m analysis {missing[0]} run): {study.name}'s {args.stage} "
                  "are not drawn")
            continue
        draw(RESULTS, args.out or Path(args.stage))
        print(f"{study.name}: {args.stage} into {args.out or args.stage}/")


if __name__ == "__main__":
    main()
