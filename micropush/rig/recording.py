"""A recording: what a rig, the rig emulator or the tracker run on a video writes, one row per
frame, and what a calibration reads (docs/rig.md, Contract 1).

Columns (px, s, rad, Hz; x right, y up): t, frame, robot_x, robot_y, cell_x, cell_y, robot_ok,
cell_ok, heading, freq (the field command from this frame until the next; NaN where none is known,
as for a video); optional u_x, u_y, flow_speed, waypoint, robot_track. A JSON sidecar beside it
(`<name>.json`) names the px size (um per px), the frame rate (Hz), the radii (px), the channel and
where the recording came from.
"""

from __future__ import annotations

import json
import math
import os
from pathlib import Path

import numpy as np
import pandas as pd

from micropush.atomic import atomic, write_atomic
from micropush.units import UM_PER_PX

COLUMNS = ("t", "frame", "robot_x", "robot_y", "cell_x", "cell_y", "robot_ok", "cell_ok", "heading", "freq")
# robot_track: which tracked object the robot's row is (a MagScope sheet's name passes to another
# robot once the first leaves the image; micropush.rig.magscope numbers the tracks)
OPTIONAL = ("u_x", "u_y", "flow_speed", "waypoint", "robot_track")
SUFFIXES = (".parquet", ".csv")


class RecordingError(ValueError):
    """A recording that cannot be used; the message is one line."""


def sidecar(path: str | os.PathLike) -> Path:
    """The JSON sidecar of a recording file."""
    return Path(path).with_suffix(".json")


def check(df: pd.DataFrame, name: str) -> None:
    """Refuse in one line what no calibration should read: a missing column, a time that does not
    increase, a frame index that repeats, a detected object at a non-finite position."""
    missing = [c for c in COLUMNS if c not in df.columns]
    if missing:
        raise RecordingError(f"{name} is not allowed: it lacks the column(s) {', '.join(missing)} "
                             f"(a recording has {', '.join(COLUMNS)})")
    if len(df) == 0:
        raise RecordingError(f"{name} is not allowed: it has no rows")
    t = df["t"].to_numpy(dtype=float)
    if not np.isfinite(t).all():
        raise RecordingError(f"{name} is not allowed: its t holds values that are not finite (row "
                             f"{int(np.flatnonzero(~np.isfinite(t))[0])})")
    if len(t) > 1 and not (np.diff(t) > 0).all():
        row = int(np.flatnonzero(np.diff(t) <= 0)[0]) + 1
        raise RecordingError(f"{name} is not allowed: its t must increase from row to row (row {row}: "
                             f"{t[row - 1]:g} then {t[row]:g} s)")
    for obj in ("robot", "cell"):
        ok = df[f"{obj}_ok"].astype(bool).to_numpy()
        xy = df[[f"{obj}_x", f"{obj}_y"]].to_numpy(dtype=float)
        bad = ok & ~np.isfinite(xy).all(axis=1)
        if bad.any():
            raise RecordingError(f"{name} is not allowed: row {int(np.flatnonzero(bad)[0])} has {obj}_ok true "
                                 f"but a {obj} position that is not finite")


def write(df: pd.DataFrame, path: str | os.PathLike, meta: dict, extra: tuple[str, ...] = ()) -> Path:
    """Write a recording (Parquet or CSV by suffix) and its sidecar, atomically, after `check`;
    `extra`: further columns kept after the contract's (a served episode's timings)."""
    path = Path(path)
    if path.suffix not in SUFFIXES:
        raise RecordingError(f"-o {str(path)!r} is not allowed: a recording is .parquet or .csv")
    df = df[[c for c in COLUMNS + OPTIONAL + tuple(extra) if c in df.columns]].reset_index(drop=True)
    check(df, str(path))
    write_atomic(df, path)
    text = json.dumps(_plain(meta), indent=2, sort_keys=True) + "\n"
    atomic(sidecar(path), lambda tmp: Path(tmp).write_text(text))
    return path


def read(path: str | os.PathLike) -> tuple[pd.DataFrame, dict]:
    """A recording and its sidecar ({} where there is none), checked."""
    path = Path(path)
    if not path.is_file():
        raise RecordingError(f"recording {str(path)!r} is not allowed: no such file")
    if path.suffix not in SUFFIXES:
        raise RecordingError(f"recording {str(path)!r} is not allowed: a recording is .parquet or .csv")
    try:
        df = pd.read_parquet(path) if path.suffix == ".parquet" else pd.read_csv(path)
    except Exception as e:  # noqa: BLE001 - a foreign or truncated file
        raise RecordingError(f"recording {str(path)!r} cannot be read: {type(e).__name__}") from None
    check(df, str(path))
    meta = json.loads(sidecar(path).read_text()) if sidecar(path).is_file() else {}
    return df, meta


def _plain(v):
    if isinstance(v, dict):
        return {str(k): _plain(x) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return [_plain(x) for x in v]
    if isinstance(v, (np.floating, float)):
        return None if not math.isfinite(float(v)) else float(v)
    if isinstance(v, np.integer):
        return int(v)
    return v


def from_trace(trace: pd.DataFrame, speed_map) -> pd.DataFrame:
    """One episode's trace rows (in step order) as a recording's rows; `speed_map` (a
    micropush.sim.actuation.SpeedMap) turns each command's speed into the field's frequency."""
    trace = trace.sort_values("step", kind="stable").reset_index(drop=True)
    # trace row k holds the state after step k and the command sent during step k: the command
    # sent from that frame on is the next row's (the plant's latency delays it further)
    u_x, u_y = trace.sent_x.shift(-1), trace.sent_y.shift(-1)
    speed = np.hypot(u_x, u_y)
    heading = np.arctan2(u_y, u_x).where(speed > 0)
    return pd.DataFrame({
        "t": trace.t - trace.t.iloc[0], "frame": trace.step.astype(int), "robot_x": trace.seen_robot_x, "robot_y": trace.seen_robot_y,
        "cell_x": trace.seen_cell_x, "cell_y": trace.seen_cell_y, "robot_ok": trace.robot_ok.astype(bool),
        "cell_ok": trace.cell_ok.astype(bool), "heading": heading.ffill(), "freq": speed.map(speed_map.frequency),
        "u_x": u_x, "u_y": u_y, "flow_speed": trace.flow_speed.shift(-1), "waypoint": trace.waypoint.astype(int),
    })


def sidecar_meta(cfg, source: dict) -> dict:
    """A recording's sidecar from the run's config: px size, frame rate, radii, channel, source."""
    sim = cfg.simulator
    sensing = cfg.get("sensing") or {}
    camera = sensing.get("microscope") is not None
    dt = 1.0 / float(sensing.frame_rate) if camera else float(sim.dt)
    flow = cfg.flow
    return {"px_size_um": float(sensing.microscope.px_size) if camera else UM_PER_PX, "frame_rate": 1.0 / dt,
            "robot_radius": float(sim.robot_radius), "cell_radius": float(sim.cell_radius),
            "channel": {"axis_deg": float(flow.axis_deg), "centreline_y": float(flow.centreline_y),
                        "half_width": float(flow.half_width)},
            "source": {**source, "controller": str(cfg.controller.get("_target_")),
                       "sensing": "camera" if camera else "state"}}
