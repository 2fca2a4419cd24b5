"""What an evaluation run has finished, so that an interrupted one keeps it and a rerun resumes.

A run directory holds `status.json` while it runs and after: {"key", "seeds", "done", "of",
"complete"} and, once complete, the sha256 of its episodes.csv. `key` is a hash of what determines
the results (the run's config columns but eval.workers and eval.progress, which change how a run is
computed, not what), so a rerun resumes only the same config; `seeds` is [first, count]. The store
carries the key too (`.progress/key`). A resume refuses, in one line naming the file, a store or a
result file that is not this config's, not these seeds', truncated or corrupt. Each finished
episode is appended to `.progress/rows.jsonl` (its trace, when recorded, to `.progress/trace_<seed>.parquet`) as it arrives; a Ctrl-C, a SIGTERM or a kill loses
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

from micropush.atomic import atomic, write_atomic

STATUS = "status.json"


class ResumeError(ValueError):
    """A resume that cannot be: the message is one line."""

STORE = ".progress"


# how a run is computed, not what: a resume may change them (the results are the same bytes)
NOT_IDENTITY = ("eval.workers", "eval.progress")


def config_key(columns: dict) -> str:
    """A hash of what determines a run's results: its config columns (the values its rows carry)
    but NOT_IDENTITY."""
    text = json.dumps({k: v for k, v in columns.items() if k not in NOT_IDENTITY}, sort_keys=True, default=str)
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def file_digest(path: Path) -> str:
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def _plain(value):
    """numpy scalars as Python ones (json cannot write np.int64 or np.bool_)."""
    return value.item() if hasattr(value, "item") else str(value)


def read_status(run_dir: Path) -> dict | None:
    path = Path(run_dir) / STATUS
    return json.loads(path.read_text()) if path.exists() else None


class ResumeStore:
    """The finished episodes of one run directory."""

    def __init__(self, run_dir: Path, key: str, total: int):
        self.dir, self.key, self.total = Path(run_dir), key, int(total)
        self.store = self.dir / STORE
        self.seeds: list[int] | None = None  # the run's seeds, once started

    def status(self) -> dict | None:
        try:
            status = read_status(self.dir)
        except (json.JSONDecodeError, UnicodeDecodeError):
            status = "corrupt"
        if status is not None and not (isinstance(status, dict) and isinstance(status.get("key"), str)):
            raise ResumeError(f"{str(self.dir / STATUS)!r} is not a run's status: it is corrupt; remove the run "
                              "directory or run in another")
        return status

    def finished(self, seeds: list[int]) -> bool:
        """This config's run is already complete here; a complete status whose episodes.csv is
        not the one it recorded (truncated, edited, replaced) is refused in one line."""
        s = self.status()
        if not (s and s.get("complete") and s.get("key") == self.key and s.get("of") == self.total):
            return False
        path = self.dir / "episodes.csv"
        expected = [seeds[0], len(seeds)] if seeds else [0, 0]
        if s.get("seeds", expected) != expected:
            return False  # the same config on other seeds: evaluated anew
        if not path.exists() or ("sha256" in s and file_digest(path) != s["sha256"]):
            raise ResumeError(f"{str(path)!r} is not the file this complete run wrote (missing, truncated or changed "
                              f"since; status.json records {s.get('of')} episodes): rerun without eval.resume, or in "
                              "another directory")
        return True

    def start(self, resume: bool, seeds: list[int] | None = None) -> list[int]:
        """Begin (or, with `resume`, continue) the run of `seeds`; returns the seeds already
        finished. A store of another config or other seeds is refused on resume (its rows would
        not be this run's), and so is a corrupt one."""
        status = self.status()
        self.seeds = list(seeds) if seeds is not None else None
        if resume and status is not None and status.get("key") != self.key:
            raise ResumeError(f"eval.resume=true is not allowed in {str(self.dir)!r}: its episodes are of another "
                             "config; rerun without eval.resume, or in another directory")
        key_file = self.store / "key"
        if resume and status is None and self.store.exists():
            stored = key_file.read_text().strip() if key_file.exists() else None
            if stored != self.key:
                raise ResumeError(f"eval.resume=true is not allowed with {str(self.store)!r}: without its status.json "
                                  "nothing says its episodes are of this config; rerun without eval.resume, or in "
                                  "another directory")
        if not resume:
            shutil.rmtree(self.store, ignore_errors=True)
        self.store.mkdir(parents=True, exist_ok=True)
        atomic(key_file, lambda tmp: Path(tmp).write_text(self.key + "\n"))
        rows = self.rows(strict=True)
        if self.seeds is not None:
            foreign = sorted({r.get("seed") for r in rows if r.get("seed") not in set(self.seeds)}, key=str)
            if foreign or len({r["seed"] for r in rows}) != len(rows):
                what = f"seeds {foreign[:5]} not of this run" if foreign else "a seed twice"
                raise ResumeError(f"{str(self.store / 'rows.jsonl')!r} is not this run's store: it holds {what}; "
                                  "rerun without eval.resume, or in another directory")
        # rewritten whole: a line a kill cut short would swallow the next one appended to it
        atomic(self.store / "rows.jsonl", lambda tmp: Path(tmp).write_text("".join(json.dumps(r) + "\n" for r in rows)))
        done = [r["seed"] for r in rows]
        self._write_status(len(done), complete=False)
        return done

    def rows(self, strict: bool = False) -> list[dict]:
        """The finished episodes' rows; the last line of a killed run may be cut short and is
        dropped. `strict`: any other line that is not a row is a one-line ResumeError."""
        path = self.store / "rows.jsonl"
        if not path.exists():
            return []
        rows = []
        lines = path.read_text(errors="replace").splitlines()
        for i, line in enumerate(lines):
            try:
                row = json.loads(line)
                if not isinstance(row, dict) or "seed" not in row:
                    raise ValueError
                rows.append(row)
            except ValueError:
                if strict and i < len(lines) - 1:
                    raise ResumeError(f"{str(path)!r} is corrupt at line {i + 1}: rerun without eval.resume, or in "
                                      "another directory") from None
        return rows

    def add(self, row: dict, trace: pd.DataFrame | None) -> None:
        if trace is not None:  # the trace first: a row is only counted with its trace in place
            write_atomic(trace, self.store / f"trace_{row['seed']}.parquet")
        with open(self.store / "rows.jsonl", "a") as f:
            f.write(json.dumps(row, default=_plain) + "\n")

    def traces(self, seeds: list[int]) -> list[pd.DataFrame]:
        return [pd.read_parquet(p) for s in seeds if (p := self.store / f"trace_{s}.parquet").exists()]

    def finish(self, n: int, complete: bool) -> None:
        digest = file_digest(self.dir / "episodes.csv") if complete else None
        self._write_status(n, complete, digest)
        if complete:
            shutil.rmtree(self.store, ignore_errors=True)

    def _write_status(self, done: int, complete: bool, digest: str | None = None) -> None:
        status = {"key": self.key, "done": int(done), "of": self.total, "complete": bool(complete)}
        if self.seeds:
            status["seeds"] = [self.seeds[0], len(self.seeds)]
        if digest is not None:
            status["sha256"] = digest
        atomic(self.dir / STATUS, lambda tmp: Path(tmp).write_text(json.dumps(status) + "\n"))
