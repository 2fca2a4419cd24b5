"""Fit the plant to recordings: a simulator=<name> config for a rig, with an interval per value.

    python -m micropush.calibrate recordings=[a.parquet,b.parquet] [heldout=[c.parquet]]
        [fit=[gain_factor,tau_act,latency_steps,...]] [name=myrig] [calibration.bounds.tau_act=[0.01,0.2]]

Hydra overrides of conf/calibrate.yaml (the nominal plant `simulator`, the `calibration` group's
bounds and search). In order:

1. the recordings are read and checked (docs/rig.md, Contract 1; evenly spaced frames);
2. closed-form first guesses (`micropush.calibration.guess`): gain and latency from speed against
   lag-filtered frequency, the flow couplings from free drift;
3. the joint fit (`micropush.calibration.fit`): CMA-ES on the multi-step prediction error of
   rollouts restarted at the recorded states, the latency enumerated; a bootstrap over windows
   for 95% intervals, and the pairs that move together;
4. the report (`<out>/calibration.json`, `<out>/report.md`): values, intervals, the prediction
   error of the fitted and the nominal plant on the fitted and the held-out recordings, and the
   recordings' noise floor; with `name`, conf/simulator/<name>.yaml (usable as simulator=<name>).

A robot-only sweep (recordings where the cell is detected in no frame: the lab's speed-frequency
sweep) calibrates the actuation alone, on the recorded clock (`micropush.calibration.actuation`):
the latency and lag, the proportional gain and a monotone speed-frequency map with the stuck
threshold, each with a bootstrap interval over steps; with `name`, the map goes into the plant
config as simulator.speed_map.

Nothing is written until the fit is done; a refused input writes nothing.
"""

from __future__ import annotations

import json
import math
import os
import re
import sys
import time
from datetime import datetime
from pathlib import Path

import numpy as np
from omegaconf import DictConfig, OmegaConf

from micropush.config import CONF_DIR, one_line
from micropush.schema.calibration import CONTINUOUS_SIMULATOR_KEYS
from micropush.schema.fields import ConfigError
from micropush.sim.simulator import substeps_for

# the flow quantities: from the motion, a flow coupling is seen only times the flow it multiplies
FLOW = ("flow_coupling_robot", "flow_coupling_cell", "flow_scale")
NAME = re.compile(r"^[A-Za-z][A-Za-z0-9_]*$")
# a value whose 95% interval reaches further than this fraction of it is reported weakly identified
WEAK = 0.05
# substeps a replayed frame may take (simulator.n_sub's own bound): a recording at 0.006 fps would
# otherwise ask the replay for gigabytes of draws
MAX_SUBSTEPS = 1000


class CalibrationError(ValueError):
    """Input a calibration cannot use; one line."""


def compose(overrides: list[str]) -> DictConfig:
    from hydra import compose as hydra_compose
    from hydra import initialize_config_dir

    from micropush.schema import register

    register()
    with initialize_config_dir(config_dir=CONF_DIR, version_base="1.3"):
        return hydra_compose(config_name="calibrate", overrides=overrides)


def check(cfg: DictConfig) -> None:
    from micropush.schema import validate
    from micropush.schema.calibration import check_fit

    validate(cfg, across=False)
    check_fit(cfg)
    recs = OmegaConf.select(cfg, "recordings", throw_on_missing=False)
    if OmegaConf.is_missing(cfg, "recordings") or recs is None or len(recs) == 0:
        raise ConfigError("recordings is not allowed empty: pass recordings=[a.parquet,...] (docs/rig.md, Contract 1)")
    if cfg.split is not None and cfg.name is not None:
        raise ConfigError(f"split={cfg.split} is not allowed with name={cfg.name}: a plant is written from every step "
                          "(split holds half of them out to judge the map)")
    if cfg.name is not None:
        if not NAME.match(str(cfg.name)) or cfg.name == "default":
            raise ConfigError(f"name={cfg.name!r} is not allowed: a config name is a letter then letters, digits or "
                              "underscores, and not 'default'")
        target = conf_dir(cfg) / "simulator" / f"{cfg.name}.yaml"
        if target.exists() and not cfg.overwrite:
            raise ConfigError(f"name={cfg.name} is not allowed: {target} exists (overwrite=true replaces it)")
    if cfg.out is not None and Path(cfg.out).exists() and any(Path(cfg.out).iterdir()):
        raise ConfigError(f"out={cfg.out!r} is not allowed: it exists and is not empty")


def conf_dir(cfg: DictConfig) -> Path:
    return Path(CONF_DIR) if cfg.conf_dir is None else Path(cfg.conf_dir)


def load(paths, what: str):
    """The recordings as tracks, their sidecars, and whether each records the flow."""
    from micropush.calibration.rollouts import track
    from micropush.rig import recording

    tracks, metas, flows = [], [], []
    for p in paths:
        df, meta = recording.read(p)
        check_sidecar(meta, f"{what} {str(p)!r}")
        tracks.append(track(df, meta, f"{what} {str(p)!r}"))
        metas.append(meta)
        flows.append("flow_speed" in df and bool(df["flow_speed"].notna().any()))
    rates = {round(1.0 / t.dt, 6) for t in tracks}
    if len(rates) > 1:
        raise CalibrationError(f"{what} are not allowed together: their frame rates differ ({', '.join(f'{r:g}' for r in sorted(rates))} "
                               "fps); calibrate each rate on its own")
    return tracks, metas, flows


# the sidecar's numbers a calibration reads, each > 0 and finite (the channel's centreline and axis
# finite); a NaN radius would calibrate to NaN and write it into a plant config
SIDECAR_POSITIVE = ("px_size_um", "frame_rate", "robot_radius", "cell_radius", "workspace_half_extent_px")


def check_sidecar(meta: dict, name: str) -> None:
    for key in SIDECAR_POSITIVE:
        v = meta.get(key)
        if v is not None and not (isinstance(v, (int, float)) and math.isfinite(v) and 0 < v <= 1e6):
            raise CalibrationError(f"{name} is not allowed: its sidecar's {key}={v!r} (a number in (0, 1e6])")
    for key, v in (meta.get("channel") or {}).items():
        if not (isinstance(v, (int, float)) and math.isfinite(v)) or (key == "half_width" and not v > 0):
            raise CalibrationError(f"{name} is not allowed: its sidecar's channel.{key}={v!r} (a finite number"
                                   f"{', > 0' if key == 'half_width' else ''})")


def plan(cfg: DictConfig, flows: list[bool]) -> tuple[list[str], list[str]]:
    """The quantities searched, and what was said about the ones that are not."""
    names, notes = list(cfg.fit), []
    asked = [n for n in names if n in FLOW]
    if asked and not all(flows):
        raise CalibrationError(f"fit={','.join(asked)} is not allowed with these recordings: "
                               f"{sum(not f for f in flows)} of them hold no flow_speed, and from the motion alone a flow "
                               "coupling is seen only times the flow's amplitude; record the flow or drop it from fit")
    if all(n in names for n in FLOW):
        names.remove("flow_coupling_cell")
        notes.append("flow_scale, flow_coupling_robot and flow_coupling_cell are not separable: only flow_scale x "
                     "flow_coupling_cell and flow_scale x flow_coupling_robot are seen; flow_coupling_cell is held at its "
                     "nominal value and the products are reported")
    if not any(flows):
        notes.append("the recordings hold no flow_speed: they are replayed as still fluid")
    return names, notes


def robot_only(paths) -> bool:
    """Whether every recording is a robot-only sweep (the cell detected in no frame)."""
    from micropush.rig import recording

    return all(not recording.read(p)[0]["cell_ok"].any() for p in paths)


def run_actuation(cfg: DictConfig) -> dict:
    """The actuation of one robot-only sweep: what the report holds."""
    from micropush.calibration import actuation
    from micropush.rig import recording

    t0, c0 = time.perf_counter(), time.process_time()
    if len(cfg.recordings) != 1:
        raise CalibrationError(f"recordings are not allowed: {len(cfg.recordings)} robot-only sweeps; calibrate one "
                               "sweep at a time (heldout=[...] judges the others)")
    act = cfg.calibration.actuation
    lo, hi = (int(v) for v in act.latency_frames)
    tau_lo, tau_hi = (float(v) for v in cfg.calibration.bounds.tau_act)
    opts = {"latencies": range(lo, hi + 1), "taus": actuation.tau_grid(tau_lo, tau_hi, int(act.tau_points)),
            "trim_s": float(act.trim_s), "min_step_s": float(act.min_step_s), "stuck_factor": float(act.stuck_factor)}
    df, meta = recording.read(cfg.recordings[0])
    name = f"recordings {str(cfg.recordings[0])!r}"
    check_sidecar(meta, name)
    actuation.check_sweep(df, name)
    sweep = actuation.sweep_of(df, name)
    rep = actuation.calibrate(sweep, bootstrap=int(cfg.calibration.search.bootstrap),
                              seed=int(cfg.calibration.search.seed), name=name, split=cfg.split, **opts)
    notes = []
    L = rep["values"]["latency_steps"]
    if L in (lo, hi) and lo != hi:
        notes.append(f"the latency {L} frames lies on its bound calibration.actuation.latency_frames=[{lo}, {hi}]: widen it")
    if "robot_track" in df and df["robot_track"].nunique() > 1:
        notes.append(f"the sweep holds {df['robot_track'].nunique()} tracks (another robot took the sheet when one left "
                     "the image): each velocity is taken within one track, the map is the field's on both")
    held = []
    for p in cfg.heldout:
        hdf, _ = recording.read(p)
        actuation.check_sweep(hdf, f"heldout {str(p)!r}")
        hs = actuation.sweep_of(hdf, str(p))
        st = actuation.steps_of(hs, opts["min_step_s"])
        tb = actuation.tables(hs, st, [L], [rep["values"]["tau_act"]], opts["trim_s"])
        m = rep["speed_map"]
        held.append({"recording": str(p), "freq_hz": st.freq.tolist(), "measured_px_s": tb.speed[0].tolist(),
                     "map_px_s": np.interp(st.freq, m["freq_hz"], m["speed_px_s"]).tolist(),
                     "proportional_px_s": (rep["values"]["k_px_s_per_hz"] * st.freq).tolist()})
    t = df["t"].to_numpy(float)
    return {"kind": "actuation", "recordings": [str(p) for p in cfg.recordings], "heldout": held,
            "frame_rate": float((len(t) - 1) / (t[-1] - t[0])), "frames": len(df), "notes": notes,
            "nominal": {"k_f": float(cfg.simulator.k_f), "tau_act": float(cfg.simulator.tau_act),
                        "latency_steps": int(cfg.simulator.latency_steps)},
            "px_size_um": meta.get("px_size_um"), **rep,
            "identified": {k: bool(iv is not None and all(math.isfinite(x) for x in iv)
                                   and max(abs(iv[0] - rep["values"][k]), abs(iv[1] - rep["values"][k]))
                                   <= WEAK * abs(rep["values"][k])) if rep["values"][k] else bool(iv == [0.0, 0.0])
                           for k, iv in rep["intervals"].items()},
            "wall_s": time.perf_counter() - t0, "cpu_s": time.process_time() - c0}


def actuation_md(rep: dict) -> str:
    v, iv = rep["values"], rep["intervals"]
    rows = [("latency_steps", "frames"), ("tau_act", "s"), ("k_px_s_per_hz", "px/s per Hz"), ("stuck_hz", "Hz")]
    lines = [f"# Actuation of a robot-only sweep: {rep['recordings'][0]}", "",
             f"{rep['frames']} frames at {rep['frame_rate']:.4g} fps (mean), {rep['steps']} frequency steps; "
             f"{rep['wall_s']:.1f} s wall, {rep['cpu_s']:.1f} s CPU; the speed noise with no field "
             f"{rep['noise_speed_px_s']:.3g} px/s.", "",
             "| quantity | unit | fitted | 95% interval (steps resampled, latency re-chosen) |", "|---|---|---|---|"]
    for k, unit in rows:
        lines.append(f"| {k} | {unit} | {fmt(v[k])} | {'[' + ', '.join(fmt(x) for x in iv[k]) + ']' if iv[k] else '-'} |")
    lines += ["", "The speed-frequency map (monotone, piecewise linear):", "", "| Hz | px/s | 95% interval |", "|---|---|---|"]
    m, band = rep["speed_map"], rep.get("speed_map_interval")
    for i, (f, sp) in enumerate(zip(m["freq_hz"], m["speed_px_s"])):
        lines.append(f"| {f:.3f} | {sp:.2f} | {'[' + f'{band[0][i]:.2f}, {band[1][i]:.2f}' + ']' if band else '-'} |")
    for h in rep["heldout"] + ([{"recording": f"steps ({rep['split']} steps fitted)", **rep["heldout_steps"]}]
                               if "heldout_steps" in rep else []):
        meas, mp, pr = (np.asarray(h[k]) for k in ("measured_px_s", "map_px_s", "proportional_px_s"))
        sel = (np.asarray(h["freq_hz"]) >= 1) & (meas > 0)
        lines += ["", f"Held out {h['recording']}: the per-step median speed from 1 Hz up, relative error: the map "
                      f"median {np.median(np.abs(mp[sel] / meas[sel] - 1)):.1%} (max {np.max(np.abs(mp[sel] / meas[sel] - 1)):.1%}), "
                      f"the proportional gain median {np.median(np.abs(pr[sel] / meas[sel] - 1)):.1%} "
                      f"(max {np.max(np.abs(pr[sel] / meas[sel] - 1)):.1%})."]
    for n in rep["notes"]:
        lines += ["", f"- {n}"]
    return "\n".join(lines) + "\n"


def actuation_yaml(rep: dict, name: str) -> str:
    """conf/simulator/<name>.yaml of a robot-only sweep: the default plant with its actuation."""
    v, iv = rep["values"], rep["intervals"]
    m = rep["speed_map"]
    head = [f"# {name}: the actuation fitted by python -m micropush.calibrate to a robot-only sweep",
            f"# ({rep['recordings'][0]}: {rep['frames']} frames at {rep['frame_rate']:.4g} fps; report: {rep.get('out', '')}).",
            "# latency_steps counts frames of the sweep: use it at its frame rate. The rest is the nominal plant.",
            "defaults:", "  - default", "  - _self_", ""]
    body = [f"latency_steps: {int(v['latency_steps'])}  # 95% [{fmt(iv['latency_steps'][0])}, {fmt(iv['latency_steps'][1])}]"
            if iv["latency_steps"] else f"latency_steps: {int(v['latency_steps'])}",
            f"tau_act: {round(float(v['tau_act']), 6)!r}" + (f"  # 95% [{fmt(iv['tau_act'][0])}, {fmt(iv['tau_act'][1])}]" if iv["tau_act"] else ""),
            f"k_f: {round(float(v['k_px_s_per_hz']), 6)!r}  # the proportional fit, px/s per Hz"
            + (f" (95% [{fmt(iv['k_px_s_per_hz'][0])}, {fmt(iv['k_px_s_per_hz'][1])}])" if iv["k_px_s_per_hz"] else "")
            + "; the map below replaces it",
            "gain_factor: 1.0",
            (f"# stuck below {v['stuck_hz']:.4g} Hz" if v["stuck_hz"] > 0 else
             "# no stuck threshold: at every swept frequency the robot rolls faster than it wanders with no field"),
            "speed_map:",
            f"  freq_hz: [{', '.join(repr(round(float(x), 6)) for x in m['freq_hz'])}]",
            f"  speed_px_s: [{', '.join(repr(round(float(x), 6)) for x in m['speed_px_s'])}]"]
    return "\n".join(head + body) + "\n"


def run(cfg: DictConfig) -> dict:
    """The calibration of a checked config: everything the report holds."""

    from micropush.calibration import fit as fitting
    from micropush.calibration import guess
    from micropush.calibration.rollouts import Fixed, Replay, windows

    t0, c0 = time.perf_counter(), time.process_time()
    if cfg.split is not None:
        raise CalibrationError(f"split={cfg.split} is not allowed here: it holds out steps of a robot-only sweep, and "
                               "these recordings detect the cell")
    tracks, metas, flows = load(cfg.recordings, "recordings")
    held, held_metas, _ = load(cfg.heldout, "heldout recordings") if cfg.heldout else ([], [], [])
    if held and round(held[0].dt, 9) != round(tracks[0].dt, 9):
        raise CalibrationError("heldout recordings are not allowed: their frame rate differs from the fitted ones'")
    names, notes = plan(cfg, flows)
    sim, channel, dt = replay_simulator(cfg, tracks + held, metas + held_metas, notes)
    fixed = Fixed.from_simulator(sim, channel)
    nominal = {k: float(sim[k]) for k in CONTINUOUS_SIMULATOR_KEYS}
    nominal["flow_scale"], nominal["latency_steps"] = 1.0, int(sim["latency_steps"])
    bounds = {k: (float(v[0]), float(v[1])) for k, v in cfg.calibration.bounds.items()}
    lat = bounds.get("latency_steps", (nominal["latency_steps"],) * 2)
    first = guess.first_guesses(tracks, fixed, nominal, range(int(lat[0]), int(lat[1]) + 1))
    start = {k: v for k, v in first.items() if k in names and k != "latency_steps"}
    wins = windows(tracks, int(cfg.calibration.horizon), int(cfg.calibration.stride))
    if len(wins) < 2:
        raise CalibrationError(f"recordings are not allowed: they give {len(wins)} rollout window(s) of "
                               f"{cfg.calibration.horizon} frames with both objects detected at the start; record longer")
    diffusion = (float(sim["diffusion_robot"]), float(sim["diffusion_cell"]))
    samples, seed = int(cfg.calibration.samples), int(cfg.calibration.search.seed)
    replay = Replay(tracks, wins, fixed, samples, diffusion, seed)
    search = fitting.Search(**OmegaConf.to_container(cfg.calibration.search, resolve=True))
    result = fitting.fit(replay, nominal, names, bounds, search, start)
    values = result.values
    noise = guess.noise(tracks, fixed)
    noise_floor = guess.floor(noise["position_noise"], diffusion, dt, int(cfg.calibration.horizon))
    errors = {"recordings": {"fitted": fitting.rms_error(replay, values), "nominal": fitting.rms_error(replay, nominal)}}
    if held:
        hw = windows(held, int(cfg.calibration.horizon), int(cfg.calibration.stride))
        hr = Replay(held, hw, fixed, samples, diffusion, seed)
        errors["heldout"] = {"fitted": fitting.rms_error(hr, values), "nominal": fitting.rms_error(hr, nominal),
                             "windows": len(hw)}
    products = {}
    if "flow_scale" in names:
        for c in ("flow_coupling_robot", "flow_coupling_cell"):
            products[f"flow_scale x {c}"] = values["flow_scale"] * values[c]
    return {
        "recordings": [str(p) for p in cfg.recordings], "heldout": [str(p) for p in cfg.heldout],
        "frame_rate": 1.0 / dt, "frames": int(sum(len(t) for t in tracks)), "windows": len(wins),
        "horizon": int(cfg.calibration.horizon), "fit": list(cfg.fit), "searched": names, "notes": notes,
        "first_guesses": first, "nominal": nominal, "values": {k: values[k] for k in nominal},
        "intervals": {k: list(v) for k, v in result.intervals.items()},
        "not_separated": [{"a": a, "b": b, "r": r} for a, b, r in result.correlated], "products": products,
        "identified": {k: identified(values[k], iv, bounds.get(k)) for k, iv in result.intervals.items()},
        "bootstrap": search.bootstrap, "samples": samples, "loss": result.loss, "latency_losses": {str(k): v for k, v in result.latency_losses.items()},
        "rms_error_px": errors, "noise": noise, "noise_floor_px": noise_floor,
        "evaluations": result.evaluations, "wall_s": time.perf_counter() - t0, "cpu_s": time.process_time() - c0,
        "simulator": {k: sim[k] for k in ("robot_radius", "cell_radius", "n_sub")},
    }


def replay_simulator(cfg: DictConfig, tracks: list, metas: list, notes: list) -> tuple[dict, tuple, float]:
    """(the simulator config the recordings are replayed on, the channel (half_width, centreline_y,
    axis_deg), the frame interval): the radii from the first sidecar, the workspace widened to the
    sidecars' where the recorded positions need it (said in `notes`), the substeps for the frame
    rate. Refuses, in one line, positions the walls would clip and a frame rate too low to step."""
    sim = OmegaConf.to_container(cfg.simulator, resolve=True)
    meta = metas[0]
    ch = meta.get("channel") or {}
    channel = (float(ch.get("half_width", 200.0)), float(ch.get("centreline_y", 0.0)), float(ch.get("axis_deg", 0.0)))
    for key in ("robot_radius", "cell_radius"):
        if meta.get(key) is not None:
            sim[key] = float(meta[key])
    reach = max(float(np.nanmax(np.abs(np.r_[t.robot[t.robot_ok].ravel(), t.cell[t.cell_ok].ravel()]), initial=0.0))
                for t in tracks)
    need = reach + max(float(sim["robot_radius"]), float(sim["cell_radius"]))
    if need > float(sim["half_extent"]):  # the replay's walls would clip the recorded motion
        fov = max(float(m.get("workspace_half_extent_px") or 0.0) for m in metas)
        if fov < need:
            raise CalibrationError(f"recordings are not allowed with simulator.half_extent={sim['half_extent']:g}: their "
                                   f"positions reach {reach:.0f} px from the origin and the workspace's walls would clip "
                                   f"them; give simulator.half_extent={math.ceil(need)} or more")
        sim["half_extent"] = fov
        notes.append(f"the workspace widened to half-extent {fov:g} px (the recordings' sidecar) to hold their positions")
    dt = tracks[0].dt
    sim["n_sub"] = substeps_for(dt, float(sim["dt"]), int(sim["n_sub"]))
    if sim["n_sub"] > MAX_SUBSTEPS:  # each rollout holds (horizon, substeps, 4, windows) draws
        raise CalibrationError(f"recordings at {1 / dt:.3g} fps are not allowed: each frame would take {sim['n_sub']} "
                               f"substeps of the simulator's (at most {MAX_SUBSTEPS}); a recording for a fit runs at "
                               f"{sim['n_sub'] / dt / MAX_SUBSTEPS:.3g} fps or more")
    return sim, channel, dt


def identified(value: float, interval, bounds=None) -> bool:
    """The 95% interval is finite, inside the bounds, and stays within +-WEAK of the value (a
    latency: it is one integer)."""
    lo, hi = interval
    if not all(math.isfinite(x) for x in (value, lo, hi)):
        return False
    if bounds is not None and not (bounds[0] <= lo <= hi <= bounds[1]):
        return False
    return bool(max(abs(lo - value), abs(hi - value)) <= WEAK * abs(value)) if value else bool(lo == hi == 0)


def fmt(v: float) -> str:
    return f"{v:.4g}" if isinstance(v, float) and math.isfinite(v) else str(v)


def report_md(rep: dict) -> str:
    lines = [f"# Calibration of {len(rep['recordings'])} recording(s)", "",
             f"{rep['frames']} frames at {rep['frame_rate']:g} fps, {rep['windows']} rollouts of {rep['horizon']} frames; "
             f"{rep['evaluations']} plant evaluations, {rep['wall_s']:.1f} s wall, {rep['cpu_s']:.1f} s CPU.", "",
             "| quantity | nominal | first guess | fitted | 95% interval |", "|---|---|---|---|---|"]
    for k in rep["fit"]:
        iv = rep["intervals"].get(k)
        lines.append(f"| {k} | {fmt(rep['nominal'][k])} | {fmt(rep['first_guesses'].get(k, float('nan')))} | "
                     f"{fmt(rep['values'][k])} | {'[' + ', '.join(fmt(x) for x in iv) + ']' if iv else '-'} |")
    lines += ["", "RMS prediction error over the rollouts (px):", "",
              "| recordings | fitted plant | nominal plant | noise floor |", "|---|---|---|---|"]
    for which, e in rep["rms_error_px"].items():
        lines.append(f"| {which} | {e['fitted']:.3f} | {e['nominal']:.3f} | {fmt(rep['noise_floor_px'])} |")
    for n in rep["notes"]:
        lines += ["", f"- {n}"]
    weak = [k for k in rep["fit"] if rep["identified"].get(k) is False]
    if weak:
        lines += ["", f"- weakly identified (95% interval wider than +-{WEAK:.0%} of the value): {', '.join(weak)}"]
    for p in rep["not_separated"]:
        lines += ["", f"- traded against each other in the bootstrap: {p['a']} and {p['b']} (correlation {p['r']:+.2f})"]
    for k, v in rep["products"].items():
        lines += ["", f"- {k} = {v:.4g}"]
    return "\n".join(lines) + "\n"


def simulator_yaml(rep: dict, name: str) -> str:
    """conf/simulator/<name>.yaml: the default plant with the fitted values (intervals in comments)."""
    head = [f"# {name}: the plant fitted by python -m micropush.calibrate to {len(rep['recordings'])} recording(s)",
            f"# ({rep['frames']} frames at {rep['frame_rate']:g} fps; report: {rep.get('out', '')}).",
            "# latency_steps counts frames of the recordings: use it at their frame rate.",
            "defaults:", "  - default", "  - _self_", ""]
    body = []
    for k in rep["fit"]:
        if k == "flow_scale" or k not in rep["searched"]:
            continue
        iv = rep["intervals"].get(k)
        v = rep["values"][k]
        value = str(int(v)) if k == "latency_steps" else repr(round(float(v), 6))
        note = f"  # 95% [{fmt(iv[0])}, {fmt(iv[1])}], nominal {fmt(rep['nominal'][k])}" if iv else f"  # nominal {fmt(rep['nominal'][k])}"
        body.append(f"{k}: {value}{note}")
    for k in ("robot_radius", "cell_radius"):
        body.append(f"{k}: {rep['simulator'][k]!r}  # the recordings' sidecar")
    return "\n".join(head + body) + "\n"


def write(rep: dict, cfg: DictConfig) -> Path:
    """The report into `out` and, with `name`, the plant config; each file claimed as it is written
    (`atomic(..., replace=False)`): two calibrations with one `out` or one `name` at once, and the
    second is refused in one line with nothing of its own left, where both used to say "wrote"."""
    from micropush.atomic import atomic

    out = Path(cfg.out) if cfg.out is not None else Path("runs") / "calibrate" / f"{datetime.now():%Y-%m-%d_%H-%M-%S.%f}-{os.getpid()}"
    made = not out.exists()
    out.mkdir(parents=True, exist_ok=True)
    rep["out"] = str(out)
    text = json.dumps(rep, indent=2, sort_keys=True, default=float) + "\n"
    robot = rep.get("kind") == "actuation"
    try:
        atomic(out / "calibration.json", lambda tmp: Path(tmp).write_text(text), replace=False)
    except FileExistsError:
        raise CalibrationError(f"out={str(out)!r} is not allowed: another calibration wrote into it meanwhile") from None
    written = [out / "calibration.json"]
    target = None
    try:
        if cfg.name is not None:
            target = conf_dir(cfg) / "simulator" / f"{cfg.name}.yaml"
            yaml = actuation_yaml(rep, str(cfg.name)) if robot else simulator_yaml(rep, str(cfg.name))
            atomic(target, lambda tmp: Path(tmp).write_text(yaml), replace=bool(cfg.overwrite))
            written.append(target)
            if "flow_scale" in rep.get("searched", []):
                target = conf_dir(cfg) / "flow" / f"{cfg.name}.yaml"
                flow = (f"# {cfg.name}: the paper's flow felt flow_scale times as strongly (python -m micropush.calibrate; "
                        f"report: {out}).\ndefaults:\n  - poiseuille\n  - _self_\n\nscale: {round(rep['values']['flow_scale'], 6)!r}\n")
                atomic(target, lambda tmp: Path(tmp).write_text(flow), replace=bool(cfg.overwrite))
    except FileExistsError:
        for f in written:  # a refused calibration leaves nothing of its own
            f.unlink(missing_ok=True)
        if made and not any(out.iterdir()):
            out.rmdir()
        raise CalibrationError(f"name={cfg.name} is not allowed: {target} was written meanwhile by another calibration "
                               "(overwrite=true replaces it)") from None
    atomic(out / "report.md", lambda tmp: Path(tmp).write_text(actuation_md(rep) if robot else report_md(rep)))
    atomic(out / "config.yaml", lambda tmp: Path(tmp).write_text(OmegaConf.to_yaml(cfg)))
    return out


def main(argv: list[str] | None = None) -> int:
    from micropush.rig.recording import RecordingError

    argv = sys.argv[1:] if argv is None else argv
    if any(a in ("-h", "--help") for a in argv):
        print(__doc__)
        return 0
    try:
        try:
            cfg = compose(argv)
        except Exception as e:  # noqa: BLE001 - Hydra's own errors span lines
            raise ConfigError(one_line(e)) from None
        check(cfg)
        rep = run_actuation(cfg) if robot_only(cfg.recordings) else run(cfg)
        out = write(rep, cfg)
    except (ConfigError, CalibrationError, RecordingError, ValueError) as e:
        print(f"micropush: error: {e}", file=sys.stderr)
        return 2
    print(actuation_md(rep) if rep.get("kind") == "actuation" else report_md(rep), end="")
    print(f"wrote {out}" + (f" and {conf_dir(cfg) / 'simulator' / f'{cfg.name}.yaml'}" if cfg.name else ""))
    return 0


if __name__ == "__main__":
    sys.exit(main())
