"""Recovery: does a calibration find plants it was not told, and do its intervals cover them?

    python -m micropush.recovery [--datasets 20] [--minutes 1] [--workers 2] -o DIR

Dataset i draws a plant from RANGES (seeded by i), records the excitation protocol on it for
`--minutes` (one episode, seed i) and one held-out episode of the PID on square (seed 1000 + i),
and calibrates with the defaults of conf/calibrate.yaml from the nominal plant. Writes
DIR/recovery.csv, one row per dataset and fitted quantity: the truth, the fit, its 95% interval,
whether it covers the truth, the relative error, the held-out RMS prediction error of the fitted
and the nominal plant, the noise floor and the calibration's CPU time. A dataset that fails is
written to DIR/failed.csv with its one-line reason; the others are kept.
"""

from __future__ import annotations

import argparse
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np
import pandas as pd

# what the hidden plants may be: around the nominal values, as far as a real rig could differ
RANGES = {
    "gain_factor": (0.8, 1.25),
    "tau_act": (0.03, 0.12),
    "latency_steps": (0, 3),
    "mobility_ratio": (0.15, 0.45),
    "flow_coupling_robot": (0.3, 0.8),
    "mu_kinetic": (0.05, 0.18),
}
SEED = 20261222


def draw(i: int) -> dict:
    rng = np.random.default_rng([SEED, i])
    truth = {}
    for k, (lo, hi) in RANGES.items():
        truth[k] = int(rng.integers(lo, hi + 1)) if k == "latency_steps" else round(float(rng.uniform(lo, hi)), 4)
    return truth


def episode_recording(overrides: list[str], seed: int, path: Path) -> None:
    from micropush.build import build_controller, build_task
    from micropush.config import compose_config
    from micropush.rig import recording
    from micropush.rig.recording import from_trace, sidecar_meta
    from micropush.rollout import run_episode

    cfg = compose_config(overrides)
    task, controller = build_task(cfg), build_controller(cfg)
    _, trace = run_episode(task, controller, seed, trace=True)
    rows = from_trace(pd.DataFrame(trace), float(cfg.simulator.k_f))
    recording.write(rows, path, sidecar_meta(cfg, {"kind": "micropush.recovery", "seed": seed}))


def dataset(i: int, minutes: float, out: Path) -> list[dict]:
    from micropush import calibrate

    truth = draw(i)
    plant = [f"simulator.{k}={v}" for k, v in truth.items()]
    d = out / f"dataset_{i:02d}"
    steps = int(round(minutes * 3600))
    episode_recording(["controller=excitation", "task.max_cte=1e9", f"task.max_steps={steps}", *plant], i, d / "excitation.parquet")
    episode_recording(["controller=pid", "curve=square", "task.max_steps=1800", *plant], 1000 + i, d / "heldout.parquet")
    cfg = calibrate.compose([f"recordings=[{d / 'excitation.parquet'}]", f"heldout=[{d / 'heldout.parquet'}]",
                             f"fit=[{','.join(RANGES)}]"])
    calibrate.check(cfg)
    rep = calibrate.run(cfg)
    err = rep["rms_error_px"]["heldout"]
    rows = []
    for k, true in truth.items():
        lo, hi = rep["intervals"][k]
        v = rep["values"][k]
        rows.append({"dataset": i, "quantity": k, "truth": true, "fitted": v, "lo": lo, "hi": hi,
                     "covered": bool(lo <= true <= hi), "rel_error": v / true - 1.0 if true else v - true,
                     "identified": bool(rep["identified"][k]), "heldout_fitted_px": err["fitted"],
                     "heldout_nominal_px": err["nominal"], "noise_floor_px": rep["noise_floor_px"], "cpu_s": rep["cpu_s"]})
    return rows


def _one(args) -> tuple[int, list[dict] | str]:
    i, minutes, out = args
    try:
        return i, dataset(i, minutes, out)
    except Exception as e:  # noqa: BLE001 - a failed dataset is recorded with its reason; the others go on
        return i, f"{type(e).__name__}: {str(e).splitlines()[0] if str(e) else ''}"


def main(argv: list[str] | None = None) -> int:
    from micropush.atomic import write_atomic

    p = argparse.ArgumentParser(prog="python -m micropush.recovery", description=__doc__.split("\n\n")[0])
    p.add_argument("--datasets", type=int, default=20)
    p.add_argument("--minutes", type=float, default=1.0, help="of excitation per dataset (default 1)")
    p.add_argument("--workers", type=int, default=2)
    p.add_argument("-o", "--out", type=Path, required=True)
    a = p.parse_args(argv)
    for name, v, lo in (("--datasets", a.datasets, 1), ("--workers", a.workers, 1)):
        if v < lo:
            print(f"micropush: error: {name}={v} is not allowed: must be >= {lo}", file=sys.stderr)
            return 2
    if not 0 < a.minutes <= 60:
        print(f"micropush: error: --minutes={a.minutes} is not allowed: must be in (0, 60]", file=sys.stderr)
        return 2
    t0 = time.perf_counter()
    rows, failed = [], []
    with ProcessPoolExecutor(a.workers) as pool:
        for i, result in pool.map(_one, [(i, a.minutes, a.out) for i in range(a.datasets)]):
            if isinstance(result, str):
                failed.append({"dataset": i, "error": result})
                print(f"dataset {i}: failed: {result}", file=sys.stderr)
            else:
                rows += result
                print(f"dataset {i}: done ({time.perf_counter() - t0:.0f} s)")
    write_atomic(pd.DataFrame(rows), a.out / "recovery.csv")
    write_atomic(pd.DataFrame(failed, columns=["dataset", "error"]), a.out / "failed.csv")
    print(f"wrote {a.out / 'recovery.csv'}: {len(rows)} rows, {len(failed)} failed dataset(s)")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
