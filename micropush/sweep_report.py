"""A Hydra callback that names the failed jobs of a multirun (see `micropush.run`).

It lives in its own module so that `python -m micropush.run` (module `__main__`) and the
callback Hydra instantiates (by import path) share one class and its counter.
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

from hydra.experimental.callback import Callback
from omegaconf import DictConfig


class SweepReport(Callback):
    """At the end of a multirun, names the failed jobs; the command then exits 1."""

    failed = 0

    def on_multirun_start(self, config: DictConfig, **kwargs) -> None:
        self.start = time.perf_counter()

    def on_multirun_end(self, config: DictConfig, **kwargs) -> None:
        root = Path(config.hydra.sweep.dir)
        errors = sorted(root.rglob("error.txt"))
        SweepReport.failed = len(errors)
        jobs = sum(1 for d in root.rglob(".hydra") if d.parent != root)
        elapsed = time.perf_counter() - getattr(self, "start", time.perf_counter())
        print(f"micropush: sweep done: {jobs - len(errors)} of {jobs} jobs succeeded, {len(errors)} failed, "
              f"{elapsed / 60:.1f} min; results in {root}", file=sys.stderr)
        if errors:
            print(f"micropush: {len(errors)} job(s) of the sweep failed; their reasons: "
                  + ", ".join(str(e) for e in errors), file=sys.stderr)
