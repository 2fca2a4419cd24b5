"""The rig emulator: the simulator as a separate process that behaves like a rig, calling a served
controller every frame (`python -m micropush.rig`, docs/rig.md).

Each frame it sends what its sensing saw (noisy state, or the camera tracker's measurements, which
the server filters as it would a rig's) and
applies the reply through its own actuator (the rig's latency included). In real time, frames
come on a steady clock at the frame rate (1 / the plant's dt: 60 fps, or 24 with
`sensing.frame_rate=24`); a reply later than the deadline leaves the last command held, and
after `rig.zero_after` late frames in a row the field is zeroed; every late frame is counted.
With `rig.lockstep=true` there is no clock: each frame waits for its reply, and an episode equals
the in-process `python -m micropush.run task.judge=seen` run of the same overrides, byte for byte
in episodes.csv and trace.parquet.

Each finished episode is kept as it arrives (micropush.resume_store, as `micropush.run` keeps
them): a Ctrl-C, a SIGTERM or a server that stops answering writes what is finished, marks the
run incomplete and says how to finish it; `rig.resume=true rig.out=<that directory>` runs only
the missing seeds, and in lockstep writes what an uninterrupted run would have.

The run directory holds what a run's does (episodes.csv, trace.parquet, .hydra/config.yaml, so
that `python -m micropush.record` works on it), one recording per episode (recordings/), and
rig.csv: per episode the frames, late frames, zeroed frames, the server's resets and errors, the
round-trip times (p50, p99, max, ms) and whether the server's judgment agreed.
"""

from __future__ import annotations

import signal
import time
from pathlib import Path

import numpy as np
import pandas as pd
from omegaconf import DictConfig, OmegaConf

from micropush.atomic import write_atomic
from micropush.config import flatten
from micropush.sim.actuation import SpeedMap

# what must be the same on both sides for the served task to be the emulator's
SHARED = ("curve", "task")


class EmulatorError(ValueError):
    """An emulation that cannot run; one line."""


def check_server(info: dict, run: DictConfig) -> list[str]:
    """Refuse a server whose frame interval, curve or task differs from this rig's (one line);
    returns the other config keys that differ (the controller's plant belief may, on purpose)."""
    from micropush.build import control_step

    dt = float(control_step(run).get("dt", run.simulator.dt))
    if abs(float(info.get("dt", -1.0)) - dt) > 1e-12:
        raise EmulatorError(f"the server's frame interval {info.get('dt')} s is not allowed with this rig's {dt:g} s: "
                            "serve it with the same simulator.dt and sensing.frame_rate")
    mine = flatten(OmegaConf.to_container(run, resolve=True))
    theirs = flatten(info.get("config") or {})
    for group in SHARED:
        bad = sorted(k for k in set(mine) | set(theirs) if k.startswith(group + ".") and mine.get(k) != theirs.get(k))
        if bad:
            raise EmulatorError(f"the server's {bad[0]}={theirs.get(bad[0])!r} is not allowed with this rig's "
                                f"{mine.get(bad[0])!r}: serve and emulate the same {group}")
    return sorted(k for k in set(mine) | set(theirs) if mine.get(k) != theirs.get(k) and not k.startswith("eval."))


def emulate(cfg: DictConfig, choices: dict, run_group: str = "rig") -> Path:
    """Run eval.episodes episodes against the server; returns the run directory."""
    from micropush import rundir
    from micropush.build import build_task
    from micropush.jobs.eval import config_columns
    from micropush.resume_store import ResumeError
    from micropush.rig import protocol
    from micropush.rig.client import Connection, RemoteController, ServerError
    from micropush.rig.entry import ServeError, fresh_dir, run_config

    rig = cfg.rig
    run = run_config(cfg, run_group)
    try:
        out = Path(rig.out) if rig.resume else fresh_dir("rig.out", cfg.rig.out, "runs/rig")
    except ServeError as e:
        raise EmulatorError(str(e)) from None
    if rig.resume and not (out / "status.json").is_file():
        raise EmulatorError(f"rig.out={str(out)!r} is not allowed with rig.resume=true: there is no such run "
                            "directory to finish (no status.json)")
    try:
        task = build_task(run)
    except ValueError as e:
        raise EmulatorError(str(e)) from None
    task.plant.actuator.enveloped = True  # the server's envelope passed the commands: not twice
    conn = Connection(rig.server, rig["keys"])
    try:
        try:
            info = conn.request({"v": protocol.VERSION, "type": "info"}, float(rig.timeout_s))
        except ServerError as e:
            raise EmulatorError(str(e)) from None
        differ = check_server(info, run)
        dt = task.plant.dt
        deadline = None if rig.lockstep else (float(rig.deadline_ms) / 1e3 if rig.deadline_ms is not None else dt)
        # a camera's rig sends its tracker's measurements, which the server filters (not the estimate)
        camera = getattr(getattr(task.plant, "sensing", None), "microscope", None) is not None
        measured = (lambda: task.plant.sensing.tracker.measured) if camera else None
        if not camera and task.plant.predictor is not None:
            # a rig sends what it measured; the server's predictor carries it over the commands it sent
            measured = lambda: {"robot": task.plant.measured.p_r, "cell": task.plant.measured.p_c}  # noqa: E731
        remote = RemoteController(conn, deadline, float(rig.timeout_s), int(rig.zero_after), measured)
        seeds = [int(cfg.eval.seed) + i for i in range(int(cfg.eval.episodes))]
        columns = config_columns(run, choices)
        out.mkdir(parents=True, exist_ok=True)
        try:
            with rundir.exclusive(out, "rig.out", "rig"):
                timing, done = _run(task, remote, seeds, cfg, out, run, columns, choices, info, differ, dt, deadline)
        except (rundir.RunDirError, ResumeError) as e:
            raise EmulatorError(str(e)) from None
    finally:
        conn.close()
    summary = pd.DataFrame(timing)
    if len(summary):
        frames, late = int(summary.frames.sum()), int(summary.late.sum())
        print(f"micropush.rig: wrote {done} episode(s) into {out}: {frames} frames, {late} late "
              f"({100.0 * late / max(1, frames):.2f}%), {int(summary.zeroed.sum())} zeroed; round trip p50 "
              f"{summary.rtt_p50_ms.median():.3f} ms, p99 {summary.rtt_p99_ms.max():.3f} ms, max "
              f"{summary.rtt_max_ms.max():.3f} ms; server agreed on {int(summary.server_agrees.sum())}/{len(summary)}",
              flush=True)
    return out


TIMING = "rig.csv"


def _run(task, remote, seeds, cfg, out, run, columns, choices, info, differ, dt, deadline):
    """The episodes not yet finished in `out` (all of them unless rig.resume), each kept as it
    ends; what is finished is written however the run ends. Returns (timing rows, episodes written)."""
    from micropush.jobs.eval import write_results
    from micropush.resume_store import ResumeStore, config_key
    from micropush.rig.client import ServerError

    rig = cfg.rig
    store = ResumeStore(out, config_key(columns), len(seeds))
    timing = pd.read_csv(out / TIMING).to_dict("records") if rig.resume and (out / TIMING).exists() else []
    if rig.resume and store.finished(seeds):
        print(f"micropush.rig: complete already (rig.resume=true): kept {out / 'episodes.csv'}", flush=True)
        return timing, len(seeds)
    done = set(store.start(bool(rig.resume), seeds))
    timing = [t for t in timing if int(t["seed"]) in done]  # a seed cut short is rerun whole
    (out / ".hydra").mkdir(exist_ok=True)
    OmegaConf.save(run, out / ".hydra" / "config.yaml")
    todo = [s for s in seeds if s not in done]
    mode = "lockstep" if rig.lockstep else f"real time, {1.0 / dt:g} fps, deadline {deadline * 1e3:.3g} ms"
    print(f"micropush.rig: {len(todo)} episode(s)" + (f" ({len(done)} kept)" if done else "")
          + f" against {info.get('controller')} at {rig.server} ({mode})"
          + (f"; the server's config differs in {', '.join(differ[:6])}{' ...' if len(differ) > 6 else ''}"
             if differ else ""), flush=True)
    previous = signal.signal(signal.SIGTERM, _terminate)
    failure = None
    try:
        for seed in todo:
            timing.append(_episode(task, remote, seed, cfg, store, dt))
    except KeyboardInterrupt:
        failure = "interrupted"
    except ServerError as e:
        failure = str(e)
    finally:
        signal.signal(signal.SIGTERM, previous)
    n = write_results(store, seeds, columns, choices, out)
    write_atomic(pd.DataFrame(sorted(timing, key=lambda t: int(t["seed"]))), out / TIMING)
    _recordings(out, run)
    if failure is not None:
        message = (f"{failure}; kept {n} of {len(seeds)} episodes in {out} (marked incomplete in status.json); "
                   f"to finish, rerun with rig.resume=true rig.out={out}")
        if failure == "interrupted":
            print(f"micropush.rig: {message}", flush=True)
        else:
            raise EmulatorError(message)
    return timing, n


def _terminate(signum, frame):
    raise KeyboardInterrupt


def _episode(task, remote, seed: int, cfg: DictConfig, store, dt: float) -> dict:
    from micropush.rig.client import ServerError
    from micropush.rollout import Episode

    episode = Episode(task, remote.start(seed), seed, trace=bool(cfg.eval.trace))
    lockstep = bool(cfg.rig.lockstep)
    start = time.monotonic()
    k = 0
    while not episode.done:
        if not lockstep:  # the frame clock: frame k is due at start + k dt
            wait = start + k * dt - time.monotonic()
            if wait > 0:
                time.sleep(wait)
        episode.step()
        k += 1
    remote.finish(episode.obs)
    outcome = episode.result.outcome
    agrees = remote.server_outcome == outcome
    if lockstep and not agrees:
        raise ServerError(f"seed {seed}: the server judged {remote.server_outcome!r}, this rig {outcome!r}: the two "
                          "do not serve the same task")
    row = episode.row()
    store.add(row, pd.DataFrame(episode.trace_columns()) if episode.trace is not None else None)
    rtt = np.asarray(remote.rtt) * 1e3 if remote.rtt else np.full(1, np.nan)
    return {"seed": seed, "outcome": outcome, "server_outcome": remote.server_outcome, "server_agrees": agrees,
            **remote.counts, "late_share": remote.counts["late"] / max(1, remote.counts["frames"]),
            "rtt_p50_ms": float(np.median(rtt)), "rtt_p99_ms": float(np.percentile(rtt, 99)),
            "rtt_max_ms": float(rtt.max()), "wall_s": time.monotonic() - start}


def _recordings(out: Path, run: DictConfig) -> None:
    """One recording per episode from the trace (what the rig saw and sent), as micropush.record writes."""
    from micropush.rig import recording
    from micropush.rig.recording import from_trace, sidecar_meta

    trace_file = out / "trace.parquet"
    if not trace_file.exists():
        return
    trace = pd.read_parquet(trace_file)
    meta = sidecar_meta(run, {"kind": "micropush.rig", "run": str(out)})
    for seed in sorted(trace.seed.unique()):
        rows = from_trace(trace[trace.seed == seed], SpeedMap.of(run.simulator))
        recording.write(rows, out / "recordings" / f"seed_{int(seed):04d}.parquet", {**meta, "seed": int(seed)})
