"""What a study is: its experiment, where its sweep writes, how its rows are published, and which
tables and figures it draws from them. Each study module declares its own (`STUDIES` there);
analysis.studies lists the modules."""

from __future__ import annotations

import subprocess
import sys
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path


def run_module(module: str, *args: str, env: dict | None = None) -> int:
    """`python -m module args` in a process of its own, the command printed first; its exit status.
    A study's steps run the project's CLIs this way (analysis/ imports neither torch nor cvxpy)."""
    command = [sys.executable, "-m", module, *args]
    print(" ".join(command[1:]), flush=True)
    return subprocess.run(command, env=env).returncode


@dataclass(frozen=True)
class Publish:
    """How a study's rows go into analysis/results/<study> (`analysis.publish.publish_eval`)."""

    trace_seeds: tuple[int, ...] = ()   # the seeds whose per-step traces are kept
    format: str = "csv"                 # of episodes: csv, or parquet for large grids
    keep: str | None = None             # keep the published rows of every value of this column (or
    #                                     comma-separated columns) that the new runs have none of
    phases: bool = False                # join each row with its trace's per-phase columns (analysis.gating)


@dataclass(frozen=True)
class Study:
    """A study: `run` runs its experiment (`micropush.run experiment=<experiment>`, or its own
    `steps` where it is more than one experiment), then `after`, then publishes the rows its sweep
    wrote into analysis/results/<results>; `tables` and `figures` draw from there."""

    name: str
    about: str
    tables: Callable[[Path, Path], None] | None = None    # (results root, out dir)
    figures: Callable[[Path, Path], None] | None = None   # (results root, out dir)
    sweep: str | None = None                              # the experiment's hydra.sweep.dir; None: no rows to publish
    experiment: str | None = None                         # conf/experiment/<this>.yaml; None: the study's name,
    #                                                       where it has a sweep (else it has no experiment)
    steps: Callable[[], int] | None = None                # instead of one experiment: its own steps (exit status)
    after: Callable[[], int] | None = None                # after the experiment, before publishing (exit status)
    results: str | None = None                            # publishes into analysis/results/<this>; None: its name
    publish: Publish = field(default_factory=Publish)
    trainings: tuple[str, str] | None = None              # (results subdir, train-dir pattern) of its training logs
    blas_pin: bool = False                                # run with OpenBLAS's Haswell kernels (its rows were)
    failed_jobs_ok: bool = False                          # publish what arrived when some jobs fail
    needs: tuple[str, ...] = ()                           # other studies whose results it reads

    @property
    def runs(self) -> str | None:
        """The experiment its `run` runs (None: it has none, or its own `steps`)."""
        return self.experiment or (self.name if self.sweep else None)

    @property
    def runnable(self) -> bool:
        return self.runs is not None or self.steps is not None

    @property
    def publishes(self) -> bool:
        """Whether it has rows (its sweep's) or training logs to publish."""
        return self.sweep is not None or self.trainings is not None
