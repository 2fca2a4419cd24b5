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

from omegaconf import DictConfig, OmegaConf

from micropush.config import CONF_DIR, one_line
from micropush.schema.fields import ConfigError

# the flow quantities: from the motion, a flow coupling is seen only times the flow it multiplies
FLOW = ("flow_coupling_robot", "flow_coupling_cell", "flow_scale")
NAME = re.compile(r"^[A-Za-z][A-Za-z0-9_]*$")
# a value whose 95% interval reaches further than this fraction of it is reported weakly identified
WEAK = 0.05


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
    from micropush.calibration.replay import track
    from micropush.rig import recording

    tracks, metas, flows = [], [], []
    for p in paths:
        df, meta = recording.read(p)
        tracks.append(track(df, meta, f"{what} {str(p)!r}"))
        metas.append(meta)
        flows.append("flow_speed" in df and bool(df["flow_speed"].notna().any()))
    rates = {round(1.0 / t.dt, 6) for t in tracks}
    if len(rates) > 1:
        raise CalibrationError(f"{what} are not allowed together: their frame rates differ ({', '.join(f'{r:g}' for r in sorted(rates))} "
                               "fps); calibrate each rate on its own")
    return tracks, metas, flows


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


def run(cfg: DictConfig) -> dict:
    """The calibration of a checked config: everything the report holds."""

    from micropush.calibration import fit as fitting
    from micropush.calibration import guess
    from micropush.calibration.replay import Fixed, Replay, windows

    t0, c0 = time.perf_counter(), time.process_time()
    tracks, metas, flows = load(cfg.recordings, "recordings")
    held, held_metas, _ = load(cfg.heldout, "heldout recordings") if cfg.heldout else ([], [], [])
    if held and round(held[0].dt, 9) != round(tracks[0].dt, 9):
        raise CalibrationError("heldout recordings are not allowed: their frame rate differs from the fitted ones'")
    names, notes = plan(cfg, flows)
    sim = OmegaConf.to_container(cfg.simulator, resolve=True)
    meta = metas[0]
    ch = meta.get("channel") or {}
    channel = (float(ch.get("half_width", 200.0)), float(ch.get("centreline_y", 0.0)), float(ch.get("axis_deg", 0.0)))
    for key in ("robot_radius", "cell_radius"):
        if meta.get(key) is not None:
            sim[key] = float(meta[key])
    dt = tracks[0].dt
    sim["n_sub"] = max(1, round(int(sim["n_sub"]) * dt / float(sim["dt"])))
    fixed = Fixed.from_simulator(sim, channel)
    nominal = {k: float(sim[k]) for k in ("gain_factor", "tau_act", "mobility_ratio", "flow_coupling_robot",
                                           "flow_coupling_cell", "mu_static", "mu_kinetic")}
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
        "identified": {k: identified(values[k], iv) for k, iv in result.intervals.items()},
        "bootstrap": search.bootstrap, "samples": samples, "loss": result.loss, "latency_losses": {str(k): v for k, v in result.latency_losses.items()},
        "rms_error_px": errors, "noise": noise, "noise_floor_px": noise_floor,
        "evaluations": result.evaluations, "wall_s": time.perf_counter() - t0, "cpu_s": time.process_time() - c0,
        "simulator": {k: sim[k] for k in ("robot_radius", "cell_radius", "n_sub")},
    }


def identified(value: float, interval) -> bool:
    """The 95% interval stays within +-WEAK of the value (a latency: it is one integer)."""
    lo, hi = interval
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
    from micropush.atomic import atomic

    out = Path(cfg.out) if cfg.out is not None else Path("runs") / "calibrate" / f"{datetime.now():%Y-%m-%d_%H-%M-%S.%f}-{os.getpid()}"
    out.mkdir(parents=True, exist_ok=True)
    rep["out"] = str(out)
    text = json.dumps(rep, indent=2, sort_keys=True, default=float) + "\n"
    atomic(out / "calibration.json", lambda tmp: Path(tmp).write_text(text))
    atomic(out / "report.md", lambda tmp: Path(tmp).write_text(report_md(rep)))
    atomic(out / "config.yaml", lambda tmp: Path(tmp).write_text(OmegaConf.to_yaml(cfg)))
    if cfg.name is not None:
        target = conf_dir(cfg) / "simulator" / f"{cfg.name}.yaml"
        atomic(target, lambda tmp: Path(tmp).write_text(simulator_yaml(rep, str(cfg.name))))
        if "flow_scale" in rep["searched"]:
            flow = (f"# {cfg.name}: the paper's flow felt flow_scale times as strongly (python -m micropush.calibrate; "
                    f"report: {out}).\ndefaults:\n  - poiseuille\n  - _self_\n\nscale: {round(rep['values']['flow_scale'], 6)!r}\n")
            atomic(conf_dir(cfg) / "flow" / f"{cfg.name}.yaml", lambda tmp: Path(tmp).write_text(flow))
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
        rep = run(cfg)
        out = write(rep, cfg)
    except (ConfigError, CalibrationError, RecordingError, ValueError) as e:
        print(f"micropush: error: {e}", file=sys.stderr)
        return 2
    print(report_md(rep), end="")
    print(f"wrote {out}" + (f" and {conf_dir(cfg) / 'simulator' / f'{cfg.name}.yaml'}" if cfg.name else ""))
    return 0


if __name__ == "__main__":
    sys.exit(main())
