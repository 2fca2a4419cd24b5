"""The lab's MagScope workbooks (docs/rig.md): one Excel workbook per run, one row per camera frame.

Sheets: "Magnetic Field Actions" (Frame, Alpha (rad): the field's heading, Gamma (rad): its tilt,
Rolling Frequency (Hz), ...), "Robot 1", "Robot 2", ... and "Cell 1", ... (Frame, Time(s) or
Times, Pos X, Pos Y in um or in camera px, pixel2um, ...). Column names and units differ between
versions of the rig software: `read_workbook` reads the header, takes what it finds, checks it
(monotonic time, finite positions) and returns what it assumed beside the recording.

Frames: a workbook's positions are image coordinates (x right, y down, um or camera px); a
recording's are the simulator's (px of `px_size` um, x right, y up, about an origin). The
heading follows the y flip (heading = -Alpha), unless `y_up`.
"""

from __future__ import annotations

import math
import os
import re
from pathlib import Path

import numpy as np
import pandas as pd

from micropush.rig.recording import RecordingError
from micropush.task.curves import UM_PER_PX

ACTIONS = "Magnetic Field Actions"
ACTION_COLUMNS = ("Frame", "Bx (%)", "By (%)", "Bz (%)", "Alpha (rad)", "Gamma (rad)", "Rolling Frequency (Hz)",
                  "Psi (rad)", "Gradient?", "Equal Field?", "Acoustic Frequency (Hz)", "Sensor Bx", "Sensor By", "Sensor Bz")
TRACK_COLUMNS = ("Frame", "Time(s)", "Pos X (um)", "Pos Y (um)", "Vel X (um/s)", "Vel Y (um/s)", "Vel Mag (um/s)",
                 "Acc X", "Acc Y", "Acc Mag", "Blur", "Area (um^2)", "pixel2um", "Path X (um)", "Path Y (um)")


def _col(df: pd.DataFrame, *patterns: str) -> str | None:
    """The first column whose name matches one of the patterns (case-insensitive, from the start)."""
    for p in patterns:
        rx = re.compile(p, re.IGNORECASE)
        for c in df.columns:
            if rx.match(str(c).strip()):
                return c
    return None


def _track(df: pd.DataFrame, sheet: str, name: str) -> tuple[pd.DataFrame, list[str]]:
    """A robot or cell sheet as Frame, t, x_um, y_um; and what was assumed."""
    said = []
    frame = _col(df, r"frame$")
    x, y = _col(df, r"pos x"), _col(df, r"pos y")
    if frame is None or x is None or y is None:
        raise RecordingError(f"{name} sheet {sheet!r} is not allowed: it needs Frame, Pos X and Pos Y columns (it has "
                             f"{', '.join(map(str, df.columns))})")
    t = _col(df, r"time\(s\)", r"times?\b", r"time")
    scale = 1.0
    in_px = "px" in str(x).lower() or "um" not in str(x).lower()
    if in_px:
        p2u = _col(df, r"pixel2um")
        if p2u is None:
            raise RecordingError(f"{name} sheet {sheet!r} is not allowed: its positions are in camera px ({x!r}) and "
                                 "it has no pixel2um column to convert them")
        scale = float(pd.to_numeric(df[p2u], errors="coerce").median())
        said.append(f"{sheet}: positions in camera px, converted with pixel2um = {scale:g} um/px")
    out = pd.DataFrame({"frame": pd.to_numeric(df[frame], errors="coerce"),
                        "x_um": pd.to_numeric(df[x], errors="coerce") * scale,
                        "y_um": pd.to_numeric(df[y], errors="coerce") * scale})
    if t is not None:
        out["t"] = pd.to_numeric(df[t], errors="coerce")
    else:
        said.append(f"{sheet}: no time column; time from the frame index")
    if out.frame.isna().any():
        raise RecordingError(f"{name} sheet {sheet!r} is not allowed: its Frame column holds a value that is not a "
                             f"number (row {int(np.flatnonzero(out.frame.isna())[0]) + 2})")
    return out, said


def read_workbook(path: str | os.PathLike, px_size: float = UM_PER_PX, fps: float | None = None,
                  origin_um: tuple[float, float] | None = None, y_up: bool = False,
                  robot: int = 1, cell: int = 1) -> tuple[pd.DataFrame, dict, list[str]]:
    """A MagScope workbook as a recording (Contract 1 rows), its sidecar and what was assumed.

    Args:
        px_size: um per simulator px of the recording (the project's 0.345).
        fps: the frame rate (Hz); None: from the time column (the median interval), else 24.
        origin_um: the image point (um) at the simulator's origin; None: the middle of the tracks'
            extent (said so).
        y_up: the workbook's y and Alpha already point up (no flip).
        robot, cell: which "Robot i" and "Cell j" sheets.
    """
    from openpyxl.utils.exceptions import InvalidFileException

    path = Path(path)
    name = f"workbook {str(path)!r}"
    if not path.is_file():
        raise RecordingError(f"{name} is not allowed: no such file")
    try:
        sheets = pd.read_excel(path, sheet_name=None, engine="openpyxl")
    except (InvalidFileException, ValueError, KeyError, OSError) as e:
        raise RecordingError(f"{name} cannot be read as an Excel workbook: {type(e).__name__}") from None
    except Exception as e:  # noqa: BLE001 - a zip that is not a workbook, a truncated file
        raise RecordingError(f"{name} cannot be read as an Excel workbook: {type(e).__name__}") from None
    said: list[str] = []
    rname, cname = f"Robot {robot}", f"Cell {cell}"
    missing = [s for s in (ACTIONS, rname) if s not in sheets]
    if missing:
        raise RecordingError(f"{name} is not allowed: it lacks the sheet(s) {', '.join(repr(s) for s in missing)} "
                             f"(it has {', '.join(repr(s) for s in sheets)})")
    acts = sheets[ACTIONS]
    frame, alpha, freq = _col(acts, r"frame$"), _col(acts, r"alpha"), _col(acts, r"rolling freq")
    if frame is None or alpha is None or freq is None:
        raise RecordingError(f"{name} sheet {ACTIONS!r} is not allowed: it needs Frame, Alpha (rad) and Rolling "
                             f"Frequency (Hz) columns (it has {', '.join(map(str, acts.columns))})")
    actions = pd.DataFrame({"frame": pd.to_numeric(acts[frame], errors="coerce"),
                            "alpha": pd.to_numeric(acts[alpha], errors="coerce"),
                            "freq": pd.to_numeric(acts[freq], errors="coerce")})
    gamma = _col(acts, r"gamma")
    if gamma is not None:
        g = pd.to_numeric(acts[gamma], errors="coerce")
        off = (g - math.pi / 2).abs() > 1e-3
        if off.any():
            said.append(f"{ACTIONS}: {int(off.sum())} row(s) with Gamma away from pi/2 (not rolling) taken as rolling")
    rob, s = _track(sheets[rname], rname, name)
    said += s
    if cname in sheets:
        cel, s = _track(sheets[cname], cname, name)
        said += s
    else:
        cel = pd.DataFrame({"frame": rob.frame, "x_um": np.nan, "y_um": np.nan})
        said.append(f"no {cname!r} sheet: the cell is undetected in every frame")
    frames = np.union1d(np.union1d(actions.frame.dropna(), rob.frame), cel.frame).astype(int)
    by = lambda d: d.drop_duplicates("frame").set_index("frame").reindex(frames)  # noqa: E731
    a, r, c = by(actions), by(rob), by(cel)
    if "t" in r and r.t.notna().sum() > 1:
        t = r.t.to_numpy(float)
        if fps is None:
            fps = 1.0 / float(np.median(np.diff(t[np.isfinite(t)])))
            said.append(f"frame rate {fps:.4g} fps, from the time column")
        if np.isnan(t).any():  # a frame the robot sheet lacks: its time from the frame index
            t = np.where(np.isnan(t), (frames - frames[0]) / fps + np.nanmin(t), t)
    else:
        if fps is None:
            fps = 24.0
            said.append("frame rate 24 fps (the rig's; no time column)")
        t = (frames - frames[0]) / fps
    t = t - t[0]
    xs = np.concatenate([r.x_um.to_numpy(float), c.x_um.to_numpy(float)])
    ys = np.concatenate([r.y_um.to_numpy(float), c.y_um.to_numpy(float)])
    if origin_um is None:
        if not np.isfinite(xs).any():
            raise RecordingError(f"{name} is not allowed: no frame has a finite robot or cell position")
        origin_um = (float((np.nanmin(xs) + np.nanmax(xs)) / 2), float((np.nanmin(ys) + np.nanmax(ys)) / 2))
        said.append(f"origin at the middle of the tracks' extent, ({origin_um[0]:.1f}, {origin_um[1]:.1f}) um")
    sign = 1.0 if y_up else -1.0
    if not y_up:
        said.append("image y points down: y and Alpha flipped into the simulator's frame (y up)")
    to_px = lambda v, o, s=1.0: s * (v - o) / px_size  # noqa: E731
    rx, ry = to_px(r.x_um.to_numpy(float), origin_um[0]), to_px(r.y_um.to_numpy(float), origin_um[1], sign)
    cx, cy = to_px(c.x_um.to_numpy(float), origin_um[0]), to_px(c.y_um.to_numpy(float), origin_um[1], sign)
    rows = pd.DataFrame({
        "t": t, "frame": frames, "robot_x": rx, "robot_y": ry, "cell_x": cx, "cell_y": cy,
        "robot_ok": np.isfinite(rx) & np.isfinite(ry), "cell_ok": np.isfinite(cx) & np.isfinite(cy),
        "heading": sign * a.alpha.to_numpy(float), "freq": a.freq.to_numpy(float),
    })
    meta = {"px_size_um": float(px_size), "frame_rate": float(fps), "origin_um": list(origin_um), "y_up": bool(y_up),
            "source": {"kind": "magscope", "workbook": str(path), "robot_sheet": rname,
                       "cell_sheet": cname if cname in sheets else None}, "assumed": said}
    return rows, meta, said


def write_workbook(df: pd.DataFrame, meta: dict, path: str | os.PathLike) -> Path:
    """A recording as a MagScope workbook (um, image frame: y down, Alpha = -heading), atomically."""
    from micropush.atomic import atomic

    px = float(meta.get("px_size_um", UM_PER_PX))
    origin = meta.get("origin_um") or (0.0, 0.0)
    y_up = bool(meta.get("y_up", False))
    sign = 1.0 if y_up else -1.0
    n = len(df)
    frame = df["frame"].to_numpy(int)
    heading = df["heading"].to_numpy(float)  # NaN where no command is known: an empty cell
    actions = pd.DataFrame({c: np.zeros(n) for c in ACTION_COLUMNS})
    actions["Frame"] = frame
    actions["Alpha (rad)"] = sign * heading
    actions["Gamma (rad)"] = math.pi / 2
    actions["Rolling Frequency (Hz)"] = df["freq"].to_numpy(float)
    actions["Gradient?"] = actions["Equal Field?"] = 0

    def sheet(obj: str) -> pd.DataFrame:
        ok = df[f"{obj}_ok"].to_numpy(bool)
        x = np.where(ok, df[f"{obj}_x"].to_numpy(float) * px + origin[0], np.nan)
        y = np.where(ok, sign * df[f"{obj}_y"].to_numpy(float) * px + origin[1], np.nan)
        t = df["t"].to_numpy(float)
        vx, vy = np.gradient(x, t) if n > 1 else np.zeros(n), np.gradient(y, t) if n > 1 else np.zeros(n)
        s = pd.DataFrame({c: np.zeros(n) for c in TRACK_COLUMNS})
        s["Frame"], s["Time(s)"], s["Pos X (um)"], s["Pos Y (um)"] = frame, t, x, y
        s["Vel X (um/s)"], s["Vel Y (um/s)"], s["Vel Mag (um/s)"] = vx, vy, np.hypot(vx, vy)
        s["pixel2um"] = px
        s["Path X (um)"], s["Path Y (um)"] = x, y
        return s[ok]  # MagScope writes no row for a frame where the object was lost

    path = Path(path)
    if path.suffix != ".xlsx":
        raise RecordingError(f"-o {str(path)!r} is not allowed: a MagScope workbook is .xlsx")

    def save(tmp):
        # a file object: the writer judges a path by its suffix, and the temporary one is .tmp
        with open(tmp, "wb") as fh, pd.ExcelWriter(fh, engine="openpyxl") as xl:
            actions.to_excel(xl, sheet_name=ACTIONS, index=False)
            sheet("robot").to_excel(xl, sheet_name="Robot 1", index=False)
            sheet("cell").to_excel(xl, sheet_name="Cell 1", index=False)

    atomic(path, save)
    return path
