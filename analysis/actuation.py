"""The lab's real frequency sweep (tests/data/magscope/control_action_data.xlsx, MIT) calibrated
robot-only: does a speed-frequency map predict steps it was not fitted on better than the
proportional gain?

    python -m analysis actuation_sweep run        (import, calibrate every step, then each half)
    python -m analysis actuation_sweep tables|figures

The sweep is imported with no edit (`micropush.magscope import`), calibrated on every step
(`micropush.calibrate`, robot-only: conf/simulator/lab_sweep.yaml), and twice more on half its
steps (split=even, split=odd, in frequency order), each half predicting the other's per-step median
speed with its map and with its proportional gain. analysis/results/actuation_sweep/ holds the
fit (fit.json) and the tidy held-out rows (heldout.csv: one per step, fold, method).
"""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd

from analysis.collect import RESULTS
from analysis.render import facets, save, write
from analysis.study import Study, run_module

WORKBOOK = Path("tests/data/magscope/control_action_data.xlsx")
RUNS = Path("runs/actuation_sweep")


def steps() -> int:
    rec = RUNS / "sweep.parquet"
    if rc := run_module("micropush.magscope", "import", str(WORKBOOK), "-o", str(rec)):
        return rc
    shutil.rmtree(RUNS / "fit", ignore_errors=True)
    if rc := run_module("micropush.calibrate", f"recordings=[{rec}]", f"out={RUNS / 'fit'}", "name=lab_sweep",
                        "overwrite=true"):
        return rc
    rows = []
    for split in ("even", "odd"):
        out = RUNS / f"fit_{split}"
        shutil.rmtree(out, ignore_errors=True)
        if rc := run_module("micropush.calibrate", f"recordings=[{rec}]", f"out={out}", f"split={split}"):
            return rc
        rep = json.loads((out / "calibration.json").read_text())
        h = rep["heldout_steps"]
        for method, key in (("map", "map_px_s"), ("proportional", "proportional_px_s")):
            for f, meas, pred in zip(h["freq_hz"], h["measured_px_s"], h[key]):
                rows.append({"fitted": split, "method": method, "freq_hz": round(f, 6), "measured_px_s": round(meas, 6),
                             "predicted_px_s": round(pred, 6)})
    dest = RESULTS / "actuation_sweep"
    dest.mkdir(parents=True, exist_ok=True)
    pd.DataFrame(rows).to_csv(dest / "heldout.csv", index=False)
    full = json.loads((RUNS / "fit" / "calibration.json").read_text())
    keep = {k: full[k] for k in ("values", "intervals", "speed_map", "speed_map_interval", "frequencies_hz",
                                 "step_speed_px_s", "step_frames", "noise_speed_px_s", "frames", "frame_rate", "steps",
                                 "latency_choices", "notes", "cpu_s")}
    (dest / "fit.json").write_text(json.dumps(keep, indent=2, sort_keys=True) + "\n")
    print(f"wrote {dest / 'heldout.csv'} and {dest / 'fit.json'}")
    return 0


def errors(held: pd.DataFrame) -> pd.DataFrame:
    """Per method, the held-out relative error of the per-step median speed from 1 Hz up."""
    h = held[(held.freq_hz >= 1.0) & (held.measured_px_s > 0)]
    rel = (h.predicted_px_s / h.measured_px_s - 1).abs()
    g = h.assign(rel=rel).groupby("method").rel
    return pd.DataFrame({"steps": g.size(), "median": g.median(), "p90": g.quantile(0.9), "max": g.max(),
                         "within 5%": g.apply(lambda r: float((r <= 0.05).mean()))}).reset_index()


def draw(results: Path, tables: Path | None, figures: Path | None) -> None:
    root = results / "actuation_sweep"
    fit = json.loads((root / "fit.json").read_text())
    held = pd.read_csv(root / "heldout.csv")
    v, iv = fit["values"], fit["intervals"]
    if tables is not None:
        t = pd.DataFrame([
            {"quantity": "latency", "unit": "frames", "fitted": f"{v['latency_steps']}",
             "95% interval": f"[{iv['latency_steps'][0]:.0f}, {iv['latency_steps'][1]:.0f}]"},
            {"quantity": "lag tau_act", "unit": "s", "fitted": f"{v['tau_act']:.4f}",
             "95% interval": f"[{iv['tau_act'][0]:.4f}, {iv['tau_act'][1]:.4f}]"},
            {"quantity": "proportional gain k", "unit": "px/s per Hz", "fitted": f"{v['k_px_s_per_hz']:.3f}",
             "95% interval": f"[{iv['k_px_s_per_hz'][0]:.3f}, {iv['k_px_s_per_hz'][1]:.3f}]"},
            {"quantity": "stuck threshold", "unit": "Hz", "fitted": f"{v['stuck_hz']:.3f}",
             "95% interval": f"[{iv['stuck_hz'][0]:.3f}, {iv['stuck_hz'][1]:.3f}]"},
        ])
        write(t, tables / "actuation_fit",
              f"python -m micropush.calibrate on the lab's real sweep ({fit['frames']} frames at {fit['frame_rate']:.3g} "
              f"fps mean, {fit['steps']} frequency steps), robot-only; 95% intervals: the steps resampled, the latency "
              f"re-chosen in each resample; {fit['cpu_s']:.1f} s of CPU. The robot's wander with no field: "
              f"{fit['noise_speed_px_s']:.3f} px/s.")
        e = errors(held)
        out = pd.DataFrame({"prediction": e.method, "held-out steps": e.steps,
                            "median |error|": e["median"].map("{:.1%}".format), "90th percentile": e.p90.map("{:.1%}".format),
                            "max": e["max"].map("{:.1%}".format), "steps within 5%": e["within 5%"].map("{:.0%}".format)})
        write(out, tables / "actuation_heldout",
              "Each half of the sweep's steps (in frequency order: even, odd) fitted, the other half's per-step median "
              "speed (along the heading sent one latency before, each step's first second left out) predicted, from 1 Hz "
              "up: by the fitted monotone map (piecewise linear between the fitted steps) and by the proportional gain.")
    if figures is not None:
        fig, axes = facets(1, 2, (5.2, 3.6))
        ax = axes[0, 0]
        f, s = np.asarray(fit["frequencies_hz"]), np.asarray(fit["step_speed_px_s"])
        mf, ms = np.asarray(fit["speed_map"]["freq_hz"]), np.asarray(fit["speed_map"]["speed_px_s"])
        lo, hi = (np.asarray(b) for b in fit["speed_map_interval"])
        ax.fill_between(mf, lo, hi, color="C0", alpha=0.2, lw=0)
        ax.plot(mf, ms, color="C0", label="monotone map (95% band)")
        ax.plot(mf, v["k_px_s_per_hz"] * mf, color="C1", ls="--", label=f"proportional, k = {v['k_px_s_per_hz']:.2f}")
        ax.plot(f, s, "o", color="k", ms=3, label="per-step median speed")
        ax.set(xlabel="rolling frequency (Hz)", ylabel="speed (px/s)", title="the real sweep, every step fitted")
        ax.legend(fontsize=7, frameon=False)
        ax = axes[0, 1]
        h = held[held.freq_hz >= 1.0]
        for method, color in (("map", "C0"), ("proportional", "C1")):
            m = h[h.method == method]
            ax.plot(m.freq_hz, 100 * (m.predicted_px_s / m.measured_px_s - 1), "o", color=color, ms=3, label=method)
        ax.axhspan(-5, 5, color="0.9", lw=0)
        ax.axhline(0, color="0.5", lw=0.8)
        ax.set(xlabel="rolling frequency (Hz)", ylabel="held-out error (%)", title="each half predicting the other")
        ax.legend(fontsize=7, frameon=False)
        fig.tight_layout()
        save(fig, figures, "actuation")
        plt.close(fig)


STUDIES = (
    Study("actuation_sweep", "the lab's real frequency sweep, calibrated robot-only: the map against the proportional gain",
          tables=lambda results, out: draw(results, out, None), figures=lambda results, out: draw(results, None, out),
          steps=steps),
)
