"""The lab's MagScope workbooks in and out, and their action sheets replayed through the simulator.

    python -m micropush.magscope import WORKBOOK.xlsx -o recording.parquet [--um-per-px 0.345] [--fps F]
        [--px-size 0.345] [--origin X_UM Y_UM] [--y-up] [--robot 1] [--cell 1]
    python -m micropush.magscope export RECORDING -o WORKBOOK.xlsx
    python -m micropush.magscope replay WORKBOOK.xlsx -o recording.parquet [--seed 0] [--start X Y] [overrides ...]

import: the workbook as a recording (docs/rig.md, Contract 1), printing what it assumed (units,
the time column's kind, missed and lost frames, the frame rate, origin, the y flip, the other
robots). export: a recording as a workbook in the lab's layout. replay: the workbook's "Magnetic
Field Actions", one row per frame as the lab's "Apply Excel Actions" does, applied to the
simulator (Hydra overrides of the run's config pick it: simulator=rig_calibrated flow=none ...;
default flow=none: a workbook records no flow), on the recorded clock where the workbook has
one, from its first robot (and cell) positions; an action-only workbook starts the robot at
--start (simulator px). The workspace holds the recorded tracks; writes what the simulated camera
saw, as a recording beside the commands. A refused input writes nothing.
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

import numpy as np
import pandas as pd

from micropush.rig import magscope, recording
from micropush.sim.simulator import substeps_for
from micropush.units import UM_PER_PX


def parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="python -m micropush.magscope", description=__doc__.split("\n\n")[0])
    sub = p.add_subparsers(dest="command", required=True)
    for name in ("import", "replay"):
        s = sub.add_parser(name)
        s.add_argument("workbook")
        s.add_argument("-o", "--output", required=True)
        s.add_argument("--px-size", type=float, default=UM_PER_PX, help="um per simulator px (default 0.345)")
        s.add_argument("--um-per-px", type=float, default=None,
                       help="um per camera px where a sheet has no pixel2um (default: the rig's 0.345)")
        s.add_argument("--fps", type=float, default=None, help="frame rate, Hz (default: from the time column)")
        s.add_argument("--origin", type=float, nargs=2, default=None, metavar=("X_UM", "Y_UM"))
        s.add_argument("--y-up", action="store_true", help="the workbook's y and Alpha already point up")
        s.add_argument("--robot", type=int, default=1)
        s.add_argument("--cell", type=int, default=1)
        if name == "replay":
            s.add_argument("--seed", type=int, default=0)
            s.add_argument("--start", type=float, nargs=2, default=(0.0, 0.0), metavar=("X", "Y"),
                           help="an action-only workbook: the robot's start (simulator px, default 0 0)")
    s = sub.add_parser("export")
    s.add_argument("recording")
    s.add_argument("-o", "--output", required=True)
    return p


def parse(argv):
    p = parser()
    a, rest = p.parse_known_args(argv)
    # replay's Hydra overrides (key=value) may come anywhere after the workbook
    bad = [r for r in rest if a.command != "replay" or "=" not in r or r.startswith("-")]
    if bad:
        p.error(f"unrecognized arguments: {' '.join(bad)}")
    a.overrides = rest
    return a


# each numeric option's range (lower exclusive, upper inclusive) and unit: a px beyond 100 um is no
# microscope's, a frame rate beyond 10 kHz no camera's and below 0.1 Hz no recording a replay steps
BOUNDS = {"px_size": (0.0, 100.0, "um per simulator px"), "um_per_px": (0.0, 100.0, "um per camera px"),
          "fps": (0.1, 10000.0, "Hz")}


def check(a) -> None:
    for key, (lo, hi, unit) in BOUNDS.items():
        v = getattr(a, key, None)
        if v is not None and not (math.isfinite(v) and lo < v <= hi):
            raise ValueError(f"--{key.replace('_', '-')}={v!r} is not allowed: must be in ({lo:g}, {hi:g}] {unit}")
    for key in ("origin", "start"):
        v = getattr(a, key, None)
        if v is not None and not all(math.isfinite(c) and abs(c) <= 1e6 for c in v):
            raise ValueError(f"--{key}={' '.join(map(repr, v))} is not allowed: two finite numbers within +-1e6")
    for key in ("robot", "cell"):
        v = getattr(a, key, None)
        if v is not None and not 1 <= v <= 1000:
            raise ValueError(f"--{key}={v!r} is not allowed: a sheet number in [1, 1000]")
    if getattr(a, "seed", None) is not None and not 0 <= a.seed < 2**32:
        raise ValueError(f"--seed={a.seed!r} is not allowed: an integer in [0, 2^32)")
    suffixes = (".xlsx",) if a.command == "export" else recording.SUFFIXES
    if Path(a.output).suffix not in suffixes:
        raise ValueError(f"-o {a.output!r} is not allowed: must end in {' or '.join(suffixes)}")


def _replay_config(overrides: list[str], meta: dict, said: list):
    """(the overrides, flow=none first unless one is given; the run config they compose, its
    workspace widened to the workbook's tracks where it is smaller, checked)."""
    from micropush.config import compose_config
    from micropush.schema import validate

    keys = {o.split("=", 1)[0].lstrip("+") for o in overrides}
    if "flow" not in keys:
        overrides = ["flow=none", *overrides]
    reach = meta.get("workspace_half_extent_px")
    try:
        cfg = compose_config(overrides)
    except Exception as e:  # noqa: BLE001 - Hydra's composition errors span lines
        from micropush.config import one_line

        raise ValueError(one_line(e)) from None
    if reach is not None and reach > float(cfg.simulator.half_extent):
        if "simulator.half_extent" in keys:
            raise ValueError(f"simulator.half_extent={cfg.simulator.half_extent} is not allowed for this workbook: its "
                             f"tracks reach {reach:g} px from the origin (drop it, or give at least {reach:g})")
        cfg = compose_config([*overrides, f"simulator.half_extent={reach:g}"])
        said.append(f"the workspace widened to half-extent {reach:g} px to hold the recorded tracks (the simulator's "
                    "is smaller)")
    validate(cfg)
    return overrides, cfg


def _start(rows: pd.DataFrame, sim_cfg, said: list):
    """(robot and cell positions to start from, the first frame with them, whether the workbook is
    robot-only): the first frame with the robot (and the cell); without a cell, one parked in the
    corner farthest from the robot."""
    robot_only = not rows.cell_ok.any()
    first = rows[rows.robot_ok & (rows.cell_ok | robot_only)]
    if first.empty:
        raise ValueError("the workbook is not allowed for a replay: no frame has the robot"
                         + ("" if robot_only else " and the cell"))
    r0 = first[["robot_x", "robot_y"]].iloc[0].to_numpy(float)
    if robot_only:  # the cell parked in the corner farthest from the robot; the replay refuses if it is reached
        lim = float(sim_cfg.half_extent) - float(sim_cfg.cell_radius)
        c0 = np.array([-lim * np.sign(r0[0] or 1.0), -lim * np.sign(r0[1] or 1.0)])
        said.append(f"no cell in the workbook: the simulated cell parked at ({c0[0]:.0f}, {c0[1]:.0f}) px and not recorded")
    else:
        c0 = first[["cell_x", "cell_y"]].iloc[0].to_numpy(float)
    return r0, c0, int(first.index[0]), robot_only


def replay(rows: pd.DataFrame, meta: dict, overrides: list[str], seed: int) -> tuple[pd.DataFrame, dict, list[str]]:
    """The action sheet's commands applied to the configured simulator, one per recorded frame:
    each frame stepped for its own recorded interval; and what was said."""
    from hydra.utils import instantiate

    said = []
    overrides, cfg = _replay_config(overrides, meta, said)
    sim_cfg = cfg.simulator
    t = rows.t.to_numpy(float)
    dts = np.diff(t, append=t[-1] + (np.median(np.diff(t)) if len(t) > 1 else 1.0 / float(meta["frame_rate"])))
    if dts.min() < float(sim_cfg.dt) * (1 - 1e-9) / int(sim_cfg.n_sub):
        raise ValueError(f"the workbook's clock is not allowed for a replay: an interval of {dts.min():.3g} s, below the "
                         f"simulator's substep {float(sim_cfg.dt) / int(sim_cfg.n_sub):.3g} s")
    sim = instantiate(sim_cfg, flow=instantiate(cfg.flow))
    r0, c0, k0, robot_only = _start(rows, sim_cfg, said)
    obs = sim.reset(r0, c0, np.random.default_rng(seed))
    out = []
    freq, heading = np.nan_to_num(rows.freq.to_numpy(float)), np.nan_to_num(rows.heading.to_numpy(float))
    clipped = walls = 0
    lim_r = float(sim_cfg.half_extent) - float(sim_cfg.robot_radius)
    for k in range(k0, len(rows)):
        speed = sim.actuator.map.speed(freq[k])
        clipped += speed > sim.v_max
        u = speed * np.array((math.cos(heading[k]), math.sin(heading[k])))
        out.append({"t": t[k] - t[k0], "frame": int(rows.frame.iloc[k]), "robot_x": obs.p_r[0], "robot_y": obs.p_r[1],
                    "cell_x": obs.p_c[0] if not robot_only else np.nan, "cell_y": obs.p_c[1] if not robot_only else np.nan,
                    "robot_ok": obs.robot_ok, "cell_ok": obs.cell_ok and not robot_only,
                    "heading": heading[k], "freq": freq[k], "flow_speed": sim.flow.speed})
        sim.set_interval(float(dts[k]), substeps_for(float(dts[k]), float(sim_cfg.dt), int(sim_cfg.n_sub)))
        sim.step(u)
        obs = sim.observe()
        if sim.non_finite():
            raise ValueError(f"the replay is not allowed to go on: the simulated {sim.non_finite()} is not finite at frame {k}")
        walls += max(abs(sim.robot[0]), abs(sim.robot[1])) >= lim_r - 1e-9
        if robot_only and sim.gap < 5 * float(sim_cfg.robot_radius):
            raise ValueError(f"the replay is not allowed to go on: the robot reached the parked cell at frame {k}; give a "
                             "larger simulator.half_extent")
    if clipped:
        said.append(f"{int(clipped)} frame(s) ask more than the envelope v_max = {sim.v_max:g} px/s "
                    f"({sim.actuator.map.frequency(sim.v_max):.3g} Hz): clipped there (simulator.v_max to change)")
    if walls:
        said.append(f"the simulated robot met the workspace's wall in {int(walls)} frame(s)")
    info = {**meta, "source": {"kind": "micropush.magscope replay", "workbook": meta["source"]["workbook"],
                               "overrides": overrides, "seed": seed, "clipped_frames": int(clipped),
                               "wall_frames": int(walls)},
            "workspace_half_extent_px": float(sim_cfg.half_extent),
            "robot_radius": float(sim_cfg.robot_radius), "cell_radius": float(sim_cfg.cell_radius),
            "channel": {k: float(cfg.flow[k]) for k in ("half_width", "centreline_y", "axis_deg")}}
    return pd.DataFrame(out), info, said


def actions_only(path: str, sheets: dict, fps: float | None,
                 start: tuple[float, float]) -> tuple[pd.DataFrame, dict, list[str]]:
    """An action-only workbook (the "Apply Excel Actions" input, its `sheets` read) as the rows a replay reads."""
    actions, said = magscope.read_actions(sheets, f"workbook {path!r}")
    rate = 24.0 if fps is None else fps
    said.append(f"an action-only workbook: {len(actions)} frames at {rate:g} fps"
                f"{' (the rig' + chr(39) + 's; --fps to change)' if fps is None else ''}, the robot from --start "
                f"({start[0]:g}, {start[1]:g}) px")
    n = len(actions)
    rows = pd.DataFrame({"t": (actions.frame - actions.frame.iloc[0]) / rate, "frame": actions.frame,
                         "robot_x": np.r_[start[0], np.full(n - 1, np.nan)], "robot_y": np.r_[start[1], np.full(n - 1, np.nan)],
                         "cell_x": np.nan, "cell_y": np.nan, "robot_ok": np.r_[True, np.zeros(n - 1, bool)],
                         "cell_ok": False, "heading": actions.alpha, "freq": actions.freq})
    meta = {"px_size_um": UM_PER_PX, "frame_rate": rate, "source": {"kind": "magscope actions", "workbook": path}}
    return rows, meta, said


def main(argv: list[str] | None = None) -> int:
    a = parse(argv)
    try:
        check(a)
        if a.command == "export":
            df, meta = recording.read(a.recording)
            magscope.write_workbook(df, meta, a.output)
            print(f"wrote {a.output}: {len(df)} frames")
            return 0
        sheets = magscope.sheets_of(a.workbook)  # read once
        if a.command == "replay" and not magscope.robot_sheets(sheets):
            rows, meta, said = actions_only(a.workbook, sheets, a.fps, tuple(a.start))
        else:
            rows, meta, said = magscope.read_workbook(a.workbook, a.px_size, a.fps,
                                                      tuple(a.origin) if a.origin else None, a.y_up, a.robot, a.cell,
                                                      a.um_per_px, sheets)
        recording.check(rows, f"workbook {a.workbook!r}")
        if a.command == "replay":
            rows, meta, more = replay(rows, meta, a.overrides, a.seed)
            said = said + more
        recording.write(rows, a.output, meta)
    except (ValueError, recording.RecordingError) as e:
        print(f"micropush: error: {e}", file=sys.stderr)
        return 2
    for line in said:
        print(f"assumed: {line}")
    print(f"wrote {a.output}: {len(rows)} frames at {meta['frame_rate']:.4g} fps")
    return 0


if __name__ == "__main__":
    sys.exit(main())
