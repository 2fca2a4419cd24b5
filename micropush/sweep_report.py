"""A Hydra callback that reports a multirun's progress and names its failed jobs (see `micropush.run`).

The jobs of a sweep run in other processes (joblib workers, SLURM tasks), so they cannot print
one shared line. Each job, as it ends, appends one record to `<sweep dir>/.jobs.jsonl`
(`on_job_end` runs in the job's process); the sweep's own process polls that file and prints one
whole line per finished job: jobs done of total, failed, elapsed, an estimate of what is left.
Whole lines, never carriage returns: the jobs' own output cannot garble them (and in a multirun
the jobs draw no bars, `in_multirun`).

It lives in its own module so that `python -m micropush.run` (module `__main__`) and the
callback Hydra instantiates (by import path) share one class and its counter.
"""

from __future__ import annotations

import json
import os
import sys
import threading
import time
from pathlib import Path

from hydra.experimental.callback import Callback
from omegaconf import DictConfig

LEDGER = ".jobs.jsonl"  # a file, not a folder: whatever lists the job folders of a sweep sees none more
POLL_S = 2.0

# the polling thread lives here, not on the callback: Hydra pickles the callback to every job
_watch: dict = {}


def in_multirun() -> bool:
    """This process runs one job of a Hydra multirun (its progress is the sweep's line)."""
    from hydra.core.hydra_config import HydraConfig
    from hydra.types import RunMode

    return HydraConfig.initialized() and HydraConfig.get().mode == RunMode.MULTIRUN


def planned_jobs(config: DictConfig) -> int | None:
    """How many jobs the sweep will launch: the basic sweeper's product of the swept values (a
    `glob()` over a config group's options counted from `conf/`), or an optimiser's n_trials; None
    where that cannot be told (a range over floats, an unknown sweeper)."""
    sweeper = config.hydra.sweeper
    if sweeper.get("n_trials") is not None:
        return int(sweeper.n_trials)
    try:
        from hydra.core.override_parser.overrides_parser import OverridesParser
        from hydra.core.override_parser.types import Glob

        from micropush.config import CONF_DIR

        parser = OverridesParser.create()
        args = [f"{k}={v}" for k, v in (sweeper.get("params") or {}).items()] + list(config.hydra.overrides.task)
        counts = {}
        for override in parser.parse_overrides(args):  # a later value of a key replaces an earlier one
            key = override.get_key_element()
            if not override.is_sweep_override():
                counts[key] = 1
            elif isinstance(override.value(), Glob):
                options = sorted(p.stem for p in (Path(CONF_DIR) / override.key_or_group).glob("*.yaml"))
                counts[key] = len(override.value().filter(options))
            elif override.is_discrete_sweep():
                counts[key] = len(list(override.sweep_string_iterator()))
            else:
                return None
        total = 1
        for n in counts.values():
            total *= n
        return total
    except Exception:  # noqa: BLE001 - the count is a courtesy: never fail a sweep over it
        return None


def progress_line(done: int, failed: int, total: int | None, elapsed_s: float) -> str:
    """One line: jobs done of total, failed, elapsed and (once a job is done) an estimate of what is
    left, from the mean time per finished job so far."""
    of = f" of {total}" if total else ""
    line = f"micropush: sweep: {done}{of} jobs done, {failed} failed, {elapsed_s / 60:.1f} min elapsed"
    if total and 0 < done < total:
        line += f", about {elapsed_s / done * (total - done) / 60:.1f} min left"
    return line


def ledger_records(path: Path) -> list[dict]:
    """The records this sweep's jobs appended (one per ended job)."""
    if not path.exists():
        return []
    records = []
    for line in path.read_text().splitlines():
        try:
            records.append(json.loads(line))
        except json.JSONDecodeError:  # a line still being written
            continue
    return records


def read_ledger(path: Path) -> tuple[int, int]:
    """(jobs done, of which failed) from the records the jobs appended."""
    records = ledger_records(path)
    return len(records), sum(r.get("status") != "COMPLETED" for r in records)


def _report(watch: dict) -> None:
    """Print the progress line if a job has ended since the last one."""
    done, failed = read_ledger(watch["path"])
    if done != watch["seen"]:
        watch["seen"] = done
        print(progress_line(done, failed, watch["total"], time.perf_counter() - watch["start"]),
              file=sys.stderr, flush=True)


def _poll(watch: dict) -> None:
    while not watch["stop"].wait(POLL_S):
        _report(watch)


class SweepReport(Callback):
    """Prints a multirun's progress as its jobs end; at its end, a summary and the failed jobs (the
    command then exits 1)."""

    failed = 0

    def on_multirun_start(self, config: DictConfig, **kwargs) -> None:
        self.start = time.perf_counter()
        path = Path(config.hydra.sweep.dir) / LEDGER
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text("")  # a rerun (a resumed sweep) counts its own jobs
        total = planned_jobs(config)
        of = f"{total} jobs" if total else "jobs"
        print(f"micropush: sweep: {of} into {config.hydra.sweep.dir}", file=sys.stderr, flush=True)
        _watch.update(path=path, total=total, start=self.start, seen=0, stop=threading.Event())
        _watch["thread"] = threading.Thread(target=_poll, args=(_watch,), daemon=True)
        _watch["thread"].start()

    def on_job_end(self, config: DictConfig, job_return, **kwargs) -> None:
        from hydra.types import RunMode

        if config.hydra.mode != RunMode.MULTIRUN:  # a single run has no sweep to report to
            return
        status = getattr(job_return.status, "name", str(job_return.status))
        if (Path(config.hydra.runtime.output_dir) / "error.txt").exists():
            status = "FAILED"  # micropush.run keeps a sweep going past a failed job: its error.txt says so
        record = {"num": config.hydra.job.num, "status": status, "dir": str(config.hydra.runtime.output_dir)}
        path = Path(config.hydra.sweep.dir) / LEDGER
        # one short write in append mode: records of jobs ending together do not interleave
        fd = os.open(path, os.O_WRONLY | os.O_APPEND | os.O_CREAT, 0o666)
        try:
            os.write(fd, (json.dumps(record) + "\n").encode())
        finally:
            os.close(fd)

    def on_multirun_end(self, config: DictConfig, **kwargs) -> None:
        root = Path(config.hydra.sweep.dir)
        if _watch:
            _watch["stop"].set()
            _watch["thread"].join()
            _report(_watch)  # the jobs that ended since the last poll
            _watch.clear()
        # this sweep's jobs only: a sweep dir reused by an earlier sweep keeps that one's directories
        records = ledger_records(root / LEDGER)
        (root / LEDGER).unlink(missing_ok=True)
        errors = sorted(Path(r["dir"]) / "error.txt" for r in records if r.get("status") != "COMPLETED")
        SweepReport.failed = len(errors)
        jobs = len(records)
        elapsed = time.perf_counter() - getattr(self, "start", time.perf_counter())
        print(f"micropush: sweep done: {jobs - len(errors)} of {jobs} jobs succeeded, {len(errors)} failed, "
              f"{elapsed / 60:.1f} min; results in {root}", file=sys.stderr)
        if errors:
            print(f"micropush: {len(errors)} job(s) of the sweep failed; their reasons: "
                  + ", ".join(str(e) for e in errors), file=sys.stderr)
