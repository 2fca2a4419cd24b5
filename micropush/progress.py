"""What an evaluation run has finished, so that an interrupted one keeps it and a rerun resumes.

A run directory holds `status.json` while it runs and after: {"key", "done", "of", "complete"}.
`key` is a hash of the run's config columns (what every row carries), so a rerun resumes only the
same config. Each finished episode is appended to `.progress/rows.jsonl` (its trace, when
recorded, to `.progress/trace_<seed>.parquet`) as it arrives; a Ctrl-C, a SIGTERM or a kill loses
at most the episodes still running. The result files are always assembled from that store, so a
resumed run writes the same bytes as an uninterrupted one. A directory whose status says
`complete: false` is a run in progress or interrupted: `analysis.collect` leaves it out.
"""

from __future__ import annotations

import hashlib
import json
import shutil
from pathlib import Path

import pandas as pd

from micropush.results import atomic, write_atomic

STATUS = "status.json"


class ResumeError(ValueError):
    """A resume that cannot be: the message is one line."""

STORE = ".progress"


def config_key(columns: dict) -> str:
    """A hash of a run's config columns (the values its rows carry)."""
    text = json.dumps(columns, sort_keys=True, default=str)
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def _plain(value):
    """numpy scalars as Python ones (json cannot write np.int64 or np.bool_)."""
    return value.item() if hasattr(value, "item") else str(value)


def read_status(run_dir: Path) -> dict | None:
    path = Path(run_dir) / STATUS
    return json.loads(path.read_text()) if path.exists() else None


class Progress:
    """The finished episodes of one run directory."""

    def __init__(self, run_dir: Path, key: str, total: int):
        self.dir, self.key, self.total = Path(run_dir), key, int(total)
        self.store = self.dir / STORE

    def status(self) -> dict | None:
        return read_status(self.dir)

    def finished(self) -> bool:
        """This config's run is already complete here."""
        s = self.status()
        return bool(s and s.get("complete") and s.get("key") == self.key and s.get("of") == self.total
                    and (self.dir / "episodes.csv").exists())

    def start(self, resume: bool) -> list[int]:
        """Begin (or, with `resume`, continue) the run; returns the seeds already finished. A store
        of another config is refused on resume (its rows would not be this run's)."""
        status = self.status()
        if resume and status is not None and status.get("key") != self.key:
            raise ResumeError(f"eval.resume=true is not allowed in {str(self.dir)!r}: its episodes are of another "
                             "config; rerun without eval.resume, or in another directory")
        if not resume:
            shutil.rmtree(self.store, ignore_errors=True)
        self.store.mkdir(parents=True, exist_ok=True)
        rows = self.rows()
        # rewritten whole: a line a kill cut short would swallow the next one appended to it
        atomic(self.store / "rows.jsonl", lambda tmp: Path(tmp).write_text("".join(json.dumps(r) + "\n" for r in rows)))
        done = [r["seed"] for r in rows]
        self._write_status(len(done), complete=False)
        return done

    def rows(self) -> list[dict]:
        path = self.store / "rows.jsonl"
        if not path.exists():
            return []
        rows = []
        for line in path.read_text().splitlines():
            try:
                rows.append(json.loads(line))
            except json.JSONDecodeError:  # the last line of a killed run may be cut short
                continue
        return rows

    def add(self, row: dict, trace: pd.DataFrame | None) -> None:
        if trace is not None:  # the trace first: a row is only counted with its trace in place
            write_atomic(trace, self.store / f"trace_{row['seed']}.parquet")
        with open(self.store / "rows.jsonl", "a") as f:
            f.write(json.dumps(row, default=_plain) + "\n")

    def traces(self, seeds: list[int]) -> list[pd.DataFrame]:
        return [pd.read_parquet(p) for s in seeds if (p := self.store / f"trace_{s}.parquet").exists()]

    def finish(self, n: int, complete: bool) -> None:
        self._write_status(n, complete)
        if complete:
            shutil.rmtree(self.store, ignore_errors=True)

    def _write_status(self, done: int, complete: bool) -> None:
        status = {"key": self.key, "done": int(done), "of": self.total, "complete": bool(complete)}
        atomic(self.dir / STATUS, lambda tmp: Path(tmp).write_text(json.dumps(status) + "\n"))
