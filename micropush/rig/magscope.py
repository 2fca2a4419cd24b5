"""The lab's MagScope workbooks (docs/rig.md): one Excel workbook per run, one row per camera frame.

Sheets: "Magnetic Field Actions" (Frame, Alpha: the field's heading, Gamma: its tilt, Rolling
Frequency (Hz), ...), "Robot 1", "Robot 2", ... and "Cell 1", ... (Frame, a time column, Pos X,
Pos Y in um or camera px, sometimes pixel2um, ...). Column names and units differ between versions
of the rig software: `read_workbook` reads the header, takes what it finds, checks every cell it
uses and returns what it assumed beside the recording. Measured on the lab's real workbooks
(tests/data/magscope/):
- `Times` is each frame's duration (the lab's tracker adds one per frame), an older layout's
  `Time(s)` a clock: which one a column is, is decided from its values and said;
- a missed tracker frame shows as a Frame skip followed by a duplicate row: the repeat is
  dropped, the missed frame is "not detected" at a time between its neighbours';
- a robot that leaves the image keeps its last position: a frame at the very same position as the
  one before is "not detected"; a jump further than the tracker's crop in one frame is another
  object (the sheet's next robot took the name), a new track (`robot_track`);
- Alpha is a y-up angle: in image coordinates (y down) the robot moves along -Alpha, so once the
  image's y is flipped into the simulator's frame (y up) the heading is Alpha itself.

Frames: a workbook's positions are image coordinates (x right, y down); a recording's are the
simulator's (px of `px_size` um, x right, y up, about an origin).
"""

from __future__ import annotations

import math
import os
import re
from pathlib import Path

import numpy as np
import pandas as pd

from micropush.rig.recording import RecordingError
from micropush.units import UM_PER_PX

ACTIONS = "Magnetic Field Actions"
ACTION_COLUMNS = ("Frame", "Bx", "By", "Bz", "Alpha", "Gamma", "Rolling Frequency", "Psi", "Gradient?",
                  "Acoustic Frequency", "Sensor Bx", "Sensor By", "Sensor Bz")
TRACK_COLUMNS = ("Frame", "Times", "Pos X", "Pos Y", "Vel X", "Vel Y", "Vel Mag", "Blur", "Area", "Avg Area",
                 "Cropped X", "Cropped Y", "Cropped W", "Cropped H", "Stuck?", "Path X", "Path Y")
RIG_UM_PER_PX = UM_PER_PX  # the lab's camera: 3.45 um pixels behind a 10x objective (docs/rig.md)
MAX_VALUE = 1e12       # no cell of a frame, time, position (px, um), angle or frequency lies beyond this
JUMP_PX = 100.0        # a displacement per frame (image px) no tracked object makes, where no crop is recorded


def _col(df: pd.DataFrame, *patterns: str) -> str | None:
    """The first column whose name matches one of the patterns (case-insensitive, from the start)."""
    for p in patterns:
        rx = re.compile(p, re.IGNORECASE)
        for c in df.columns:
            if rx.match(str(c).strip()):
                return c
    return None


def _unit(column: str) -> str | None:
    """The unit in a column's name, "Pos X (um)" -> "um"; None where it names none."""
    m = re.search(r"\(([^)]*)\)\s*$", str(column))
    return m.group(1).strip().lower() if m else None


def numbers(df: pd.DataFrame, column: str, sheet: str, name: str, empty: bool = False) -> np.ndarray:
    """A column as floats, every cell checked: a cell that is text, a formula without a value or a
    number beyond MAX_VALUE is refused in one line naming its sheet, row and column; an empty cell
    is NaN where `empty`, else refused too."""
    from openpyxl.utils import get_column_letter

    raw = df[column]
    values = pd.to_numeric(raw, errors="coerce").to_numpy(float)
    blank = raw.isna().to_numpy() | raw.map(lambda v: isinstance(v, str) and not v.strip()).to_numpy()
    bad = (~np.isfinite(values) | (np.abs(values) > MAX_VALUE)) & ~(blank & empty)
    if bad.any():
        i = int(np.flatnonzero(bad)[0])
        where = f"{get_column_letter(list(df.columns).index(column) + 1)}{i + 2}"
        cell = raw.iloc[i]
        what = ("an empty cell (or a formula without a stored value)" if blank[i]
                else f"{cell!r}" if isinstance(cell, str) else f"{float(cell):g}")
        raise RecordingError(f"{name} sheet {sheet!r} cell {where} (column {column!r}, row {i + 2}) is not allowed: "
                             f"{what}, where a finite number within +-{MAX_VALUE:g} belongs")
    return values


def _clock(values: np.ndarray, sheet: str, column: str, name: str) -> tuple[np.ndarray, str]:
    """Each row's time since the first (s) from a time column, and which kind the column was:
    a clock (non-decreasing, rising) or each frame's duration (positive, summed)."""
    steps = np.diff(values)
    if len(values) > 2 and (steps >= 0).all() and np.median(steps) > 0:
        return values - values[0], f"{sheet}: {column!r} is a clock (it rises every frame): time since its first row"
    if (values <= 0).any():
        i = int(np.flatnonzero(values <= 0)[0])
        raise RecordingError(f"{name} sheet {sheet!r} column {column!r} is not allowed: it is no clock (it does not "
                             f"rise from row to row) and as each frame's duration it holds {values[i]:g} s at row "
                             f"{i + 2} (a duration is > 0)")
    t = np.cumsum(values)
    return t - t[0], (f"{sheet}: {column!r} is each frame's duration (it does not rise from row to row; median "
                      f"{np.median(values):.4g} s): the clock is their running sum")


def _track(df: pd.DataFrame, sheet: str, name: str, um_per_px: float | None) -> tuple[pd.DataFrame, list[str]]:
    """A robot or cell sheet as one row per frame: frame, t (s, NaN where no clock), x_um, y_um
    (NaN where not detected), track (a new number after a jump); and what was assumed."""
    said = []
    frame = _col(df, r"frame$")
    x, y = _col(df, r"pos x"), _col(df, r"pos y")
    if frame is None or x is None or y is None:
        raise RecordingError(f"{name} sheet {sheet!r} is not allowed: it needs Frame, Pos X and Pos Y columns (it has "
                             f"{', '.join(map(str, df.columns))})")
    if len(df) == 0:
        raise RecordingError(f"{name} sheet {sheet!r} is not allowed: it has no rows")
    frames = numbers(df, frame, sheet, name)
    if (frames != np.round(frames)).any() or (np.diff(frames) < 0).any():
        raise RecordingError(f"{name} sheet {sheet!r} column {frame!r} is not allowed: a frame index is an integer that "
                             "never decreases from row to row")
    # a lost object has no row: an empty position cell is no measurement (or a formula without a value)
    xs, ys = numbers(df, x, sheet, name), numbers(df, y, sheet, name)
    unit = _unit(x)
    if unit in ("um", "µm", "micron", "microns"):
        scale = 1.0
    elif unit in (None, "px", "pixel", "pixels"):
        p2u = _col(df, r"pixel2um")
        if p2u is not None:
            v = numbers(df, p2u, sheet, name)
            scale = float(np.median(v))
            if not (scale > 0 and np.allclose(v, scale, rtol=1e-6)):
                raise RecordingError(f"{name} sheet {sheet!r} column {p2u!r} is not allowed: um per camera px is one "
                                     f"value > 0 for a recording (it holds {v.min():g} to {v.max():g})")
            said.append(f"{sheet}: positions in camera px, converted with its pixel2um = {scale:g} um/px")
        else:
            scale = RIG_UM_PER_PX if um_per_px is None else float(um_per_px)
            source = "the rig's camera (--um-per-px to change)" if um_per_px is None else "--um-per-px"
            said.append(f"{sheet}: positions in camera px{'' if unit else ' (no unit in ' + repr(x) + ')'} and no "
                        f"pixel2um column: {scale:g} um/px, {source}")
    else:
        raise RecordingError(f"{name} sheet {sheet!r} column {x!r} is not allowed: its unit {unit!r} is neither um nor px")
    t_col = _col(df, r"time\(s\)", r"times?\b", r"time")
    t = np.full(len(df), np.nan)
    if t_col is not None:
        t, kind = _clock(numbers(df, t_col, sheet, name), sheet, t_col, name)
        said.append(kind)
    else:
        said.append(f"{sheet}: no time column; time from the frame index")
    out = pd.DataFrame({"frame": frames.astype(int), "t": t, "x_um": xs * scale, "y_um": ys * scale})
    # the tracker wrote a frame again after it missed the one before (or, lost, until the end): the
    # first row of a frame is its measurement and its time; a repeat says nothing new
    dup = out.frame.duplicated(keep="first")
    if dup.any():
        said.append(f"{sheet}: {int(dup.sum())} repeated Frame row(s) dropped (a missed tracker frame then a "
                    "duplicate row), the first of each kept")
    out = out[~dup].reset_index(drop=True)
    px = out[["x_um", "y_um"]].to_numpy() / scale  # image px
    same = np.r_[False, (np.diff(px, axis=0) == 0).all(axis=1)]
    if same.any():  # a tracker keeps the last position of an object it lost (it left the image)
        out.loc[same, ["x_um", "y_um"]] = np.nan
        said.append(f"{sheet}: {int(same.sum())} frame(s) at exactly the position of the frame before: the object "
                    "was lost (it left the image), not detected there")
    crop = _col(df, r"cropped w")
    bound = float(np.median(numbers(df, crop, sheet, name))) if crop is not None else 0.0
    bound = bound if bound > 0 else JUMP_PX
    ok = np.isfinite(px).all(axis=1)
    idx = np.flatnonzero(ok)
    step = np.hypot(*np.diff(px[idx], axis=0).T) / np.maximum(np.diff(out.frame.to_numpy()[idx]), 1)
    jumps = idx[1:][step > bound]
    out["track"] = np.searchsorted(jumps, np.arange(len(out)), side="right")
    if len(jumps):
        said.append(f"{sheet}: {len(jumps)} jump(s) beyond {bound:g} image px in a frame ("
                    f"{'the tracker crop' if crop is not None else 'no crop recorded'}) at frame(s) "
                    f"{', '.join(str(int(out.frame[j])) for j in jumps[:5])}: another object from there on (robot_track)")
    return out, said


def sheets_of(path: str | os.PathLike) -> dict[str, pd.DataFrame]:
    """Every sheet of a workbook, read once (calamine: the 12k-frame sweep in about a second)."""
    path = Path(path)
    name = f"workbook {str(path)!r}"
    if not path.is_file():
        raise RecordingError(f"{name} is not allowed: no such file")
    try:
        return pd.read_excel(path, sheet_name=None, engine="calamine")
    except Exception as e:  # noqa: BLE001 - a zip that is not a workbook, a truncated file: calamine's own errors
        raise RecordingError(f"{name} cannot be read as an Excel workbook: {type(e).__name__}") from None


def robot_sheets(sheets: dict) -> list[str]:
    return sorted((s for s in sheets if re.fullmatch(r"Robot \d+", s)), key=lambda s: int(s.split()[1]))


def read_actions(sheets: dict, name: str) -> tuple[pd.DataFrame, list[str]]:
    """The action sheet (the "Apply Excel Actions" input) as frame, alpha (rad), freq (Hz)."""
    if ACTIONS not in sheets:
        raise RecordingError(f"{name} is not allowed: it lacks the sheet {ACTIONS!r} (it has "
                             f"{', '.join(repr(s) for s in sheets)})")
    acts, said = sheets[ACTIONS], []
    frame, alpha, freq = _col(acts, r"frame$"), _col(acts, r"alpha"), _col(acts, r"rolling freq")
    if frame is None or alpha is None or freq is None:
        raise RecordingError(f"{name} sheet {ACTIONS!r} is not allowed: it needs Frame, Alpha and Rolling "
                             f"Frequency columns (it has {', '.join(map(str, acts.columns))})")
    if len(acts) == 0:
        raise RecordingError(f"{name} sheet {ACTIONS!r} is not allowed: it has no rows")
    for col, units in ((alpha, ("rad", None)), (freq, ("hz", None))):
        if _unit(col) not in units:
            raise RecordingError(f"{name} sheet {ACTIONS!r} column {col!r} is not allowed: its unit {_unit(col)!r} is "
                                 f"not {units[0]!r}")
    # an empty command cell: no command known for that frame (a recording's last frame)
    out = pd.DataFrame({"frame": numbers(acts, frame, ACTIONS, name), "alpha": numbers(acts, alpha, ACTIONS, name, True),
                        "freq": numbers(acts, freq, ACTIONS, name, True)})
    if (out.frame != np.round(out.frame)).any() or (np.diff(out.frame) <= 0).any():
        raise RecordingError(f"{name} sheet {ACTIONS!r} column {frame!r} is not allowed: a frame index is an integer "
                             "that rises from row to row")
    for col, lo, hi, what in ((alpha, -2 * math.pi, 2 * math.pi, "rad"), (freq, 0.0, 1000.0, "Hz")):
        v = out["alpha" if col == alpha else "freq"].to_numpy()
        bad = (v < lo) | (v > hi)
        if bad.any():
            i = int(np.flatnonzero(bad)[0])
            raise RecordingError(f"{name} sheet {ACTIONS!r} column {col!r} is not allowed: {v[i]:g} at row {i + 2}, "
                                 f"outside [{lo:g}, {hi:g}] {what}")
    gamma = _col(acts, r"gamma")
    if gamma is not None:
        off = np.abs(numbers(acts, gamma, ACTIONS, name) - math.pi / 2) > 1e-3
        rolling = off & (out.freq.to_numpy() > 0)
        if rolling.any():
            said.append(f"{ACTIONS}: {int(rolling.sum())} row(s) with a field and Gamma away from pi/2 (not rolling) "
                        "taken as rolling")
    out["frame"] = out.frame.astype(int)
    return out, said


def _robot_and_cell(sheets: dict, name: str, robot: int, rname: str, cname: str, um_per_px, said: list):
    """The robot's and the cell's tracks (frame, t, x_um, y_um, track) from their sheets; a
    missing cell sheet is a cell never detected. What was assumed is appended to `said`."""
    robots = robot_sheets(sheets)
    if not robots:
        raise RecordingError(f"{name} is not allowed: it has no robot sheet ('Robot 1', ...; it has "
                             f"{', '.join(repr(s) for s in sheets)}): an action-only workbook is for replay")
    if rname not in sheets:
        raise RecordingError(f"--robot={robot} is not allowed: {name} holds {', '.join(robots)}")
    if len(robots) > 1:
        said.append(f"the workbook holds {', '.join(robots)}: {rname} imported (--robot N for another)")
    rob, s = _track(sheets[rname], rname, name, um_per_px)
    said += s
    if cname in sheets:
        cel, s = _track(sheets[cname], cname, name, um_per_px)
        said += s
    else:
        cel = pd.DataFrame({"frame": rob.frame, "t": np.nan, "x_um": np.nan, "y_um": np.nan, "track": 0})
        said.append(f"no {cname!r} sheet: the cell is undetected in every frame")
    return rob, cel


def _frame_times(frames: np.ndarray, clock: np.ndarray, fps: float | None, rname: str, said: list):
    """(each frame's time from the first (s), the frame rate (Hz)): the robot sheet's clock, a frame
    it lacks placed between its neighbours; without a clock, frames at `fps` (else the rig's 24)."""
    if np.isfinite(clock).sum() > 1:  # a frame the robot sheet lacks: its time from its neighbours'
        known = np.isfinite(clock)
        step = float(np.median(np.diff(clock[known]) / np.diff(frames[known])))
        t = np.interp(frames, frames[known], clock[known])
        t = np.where(frames < frames[known][0], clock[known][0] - (frames[known][0] - frames) * step, t)
        t = np.where(frames > frames[known][-1], clock[known][-1] + (frames - frames[known][-1]) * step, t)
        if (~known).any():
            said.append(f"{int((~known).sum())} frame(s) missing from {rname!r}: not detected, each at a time between "
                        "its neighbours'")
        if fps is None:
            fps = 1.0 / step
            said.append(f"frame rate {fps:.4g} fps, the clock's median interval (it ranges "
                        f"{np.diff(t).min():.3g}-{np.diff(t).max():.3g} s)")
    else:
        if fps is None:
            fps = 24.0
            said.append("frame rate 24 fps (the rig's; no time column)")
        t = (frames - frames[0]) / fps
    return t - t[0], fps


def read_workbook(path: str | os.PathLike, px_size: float = UM_PER_PX, fps: float | None = None,
                  origin_um: tuple[float, float] | None = None, y_up: bool = False,
                  robot: int = 1, cell: int = 1, um_per_px: float | None = None,
                  sheets: dict | None = None) -> tuple[pd.DataFrame, dict, list[str]]:
    """A MagScope workbook as a recording (Contract 1 rows), its sidecar and what was assumed.

    Args:
        px_size: um per simulator px of the recording (the project's 0.345).
        fps: the frame rate (Hz) said in the sidecar; None: from the clock (the median interval).
        origin_um: the image point (um) at the simulator's origin; None: the middle of the tracks'
            extent (said so).
        y_up: the workbook's image y already points up (no flip); Alpha is a y-up angle either way.
        robot, cell: which "Robot i" and "Cell j" sheets (the others are named in what is said).
        um_per_px: um per camera px where a sheet in camera px has no pixel2um column (None: the
            rig's 0.345, said).
        sheets: the workbook's sheets, read already (`sheets_of`); None: read here.
    """
    path = Path(path)
    name = f"workbook {str(path)!r}"
    sheets = sheets_of(path) if sheets is None else sheets
    actions, said = read_actions(sheets, name)
    rname, cname = f"Robot {robot}", f"Cell {cell}"
    robots = robot_sheets(sheets)
    rob, cel = _robot_and_cell(sheets, name, robot, rname, cname, um_per_px, said)
    frames = np.union1d(np.union1d(actions.frame, rob.frame), cel.frame).astype(int)
    by = lambda d: d.set_index("frame").reindex(frames)  # noqa: E731
    a, r, c = by(actions), by(rob), by(cel)
    missing = int(r.x_um.isna().sum())
    t, fps = _frame_times(frames, r.t.to_numpy(float), fps, rname, said)
    if missing:
        said.append(f"{rname}: not detected in {missing} of {len(frames)} frames")
    xs = np.concatenate([r.x_um.to_numpy(float), c.x_um.to_numpy(float)])
    ys = np.concatenate([r.y_um.to_numpy(float), c.y_um.to_numpy(float)])
    if not np.isfinite(xs).any():
        raise RecordingError(f"{name} is not allowed: no frame has a finite robot or cell position")
    if origin_um is None:
        origin_um = (float((np.nanmin(xs) + np.nanmax(xs)) / 2), float((np.nanmin(ys) + np.nanmax(ys)) / 2))
        said.append(f"origin at the middle of the tracks' extent, ({origin_um[0]:.1f}, {origin_um[1]:.1f}) um")
    sign = 1.0 if y_up else -1.0
    if not y_up:
        said.append("image y points down: y flipped into the simulator's frame (y up); Alpha, a y-up angle, is the "
                    "heading")
    to_px = lambda v, o, s=1.0: s * (v - o) / px_size  # noqa: E731
    rx, ry = to_px(r.x_um.to_numpy(float), origin_um[0]), to_px(r.y_um.to_numpy(float), origin_um[1], sign)
    cx, cy = to_px(c.x_um.to_numpy(float), origin_um[0]), to_px(c.y_um.to_numpy(float), origin_um[1], sign)
    track = r.track.ffill().bfill().fillna(0).to_numpy(int)
    rows = pd.DataFrame({
        "t": t, "frame": frames, "robot_x": rx, "robot_y": ry, "cell_x": cx, "cell_y": cy,
        "robot_ok": np.isfinite(rx) & np.isfinite(ry), "cell_ok": np.isfinite(cx) & np.isfinite(cy),
        "heading": a.alpha.to_numpy(float), "freq": a.freq.to_numpy(float), "robot_track": track,
    })
    reach = np.nanmax(np.abs(np.r_[rx, ry, cx, cy]))
    meta = {"px_size_um": float(px_size), "frame_rate": float(fps), "origin_um": list(origin_um), "y_up": bool(y_up),
            "workspace_half_extent_px": float(math.ceil(reach * 1.05 + 10.0)),
            "source": {"kind": "magscope", "workbook": str(path), "robot_sheet": rname, "robot_sheets": robots,
                       "cell_sheet": cname if cname in sheets else None}, "assumed": said}
    said.append(f"the tracks reach {reach:.0f} px from the origin: a workspace of half-extent "
                f"{meta['workspace_half_extent_px']:g} px holds them (the sidecar's workspace_half_extent_px)")
    return rows, meta, said


def write_workbook(df: pd.DataFrame, meta: dict, path: str | os.PathLike) -> Path:
    """A recording as a MagScope workbook in the lab's real layout, atomically: positions in camera
    px of the rig's 0.345 um (image frame, y down), Times each frame's duration, Alpha the heading
    (a y-up angle); an object's lost frames have no row."""
    from micropush.atomic import atomic

    px = float(meta.get("px_size_um", UM_PER_PX))
    origin = meta.get("origin_um") or (0.0, 0.0)
    sign = 1.0 if bool(meta.get("y_up", False)) else -1.0
    n = len(df)
    frame = df["frame"].to_numpy(int)
    actions = pd.DataFrame({c: np.zeros(n) for c in ACTION_COLUMNS})
    actions["Frame"] = frame
    actions["Alpha"] = df["heading"].to_numpy(float)  # NaN where no command is known: an empty cell
    actions["Gamma"] = math.pi / 2
    actions["Rolling Frequency"] = df["freq"].to_numpy(float)
    actions["Psi"] = math.pi / 2

    def sheet(obj: str) -> pd.DataFrame:
        ok = df[f"{obj}_ok"].to_numpy(bool)
        t = df["t"].to_numpy(float)[ok]
        x = (df[f"{obj}_x"].to_numpy(float)[ok] * px + origin[0]) / RIG_UM_PER_PX
        y = (sign * df[f"{obj}_y"].to_numpy(float)[ok] * px + origin[1]) / RIG_UM_PER_PX
        m = len(t)
        # each row's duration since the row before (the first: the median interval), as the rig sums them
        dur = np.diff(t, prepend=t[0] - (float(np.median(np.diff(t))) if m > 1 else 1.0 / float(meta.get("frame_rate", 24.0))))
        vx = np.gradient(x, t) * RIG_UM_PER_PX if m > 1 else np.zeros(m)
        vy = np.gradient(y, t) * RIG_UM_PER_PX if m > 1 else np.zeros(m)
        cols = [c for c in TRACK_COLUMNS if not c.startswith("Cropped")]  # no tracker crop here
        s = pd.DataFrame({c: np.zeros(m) for c in cols})
        s["Frame"], s["Times"], s["Pos X"], s["Pos Y"] = frame[ok], dur, x, y
        s["Vel X"], s["Vel Y"], s["Vel Mag"] = vx, vy, np.hypot(vx, vy)
        s["Path X"], s["Path Y"] = x, y
        return s

    path = Path(path)
    if path.suffix != ".xlsx":
        raise RecordingError(f"-o {str(path)!r} is not allowed: a MagScope workbook is .xlsx")

    def save(tmp):
        # a file object: the writer judges a path by its suffix, and the temporary one is .tmp
        with open(tmp, "wb") as fh, pd.ExcelWriter(fh, engine="openpyxl") as xl:
            actions.to_excel(xl, sheet_name=ACTIONS, index=False)
            sheet("robot").to_excel(xl, sheet_name="Robot 1", index=False)
            if df["cell_ok"].any():
                sheet("cell").to_excel(xl, sheet_name="Cell 1", index=False)

    atomic(path, save)
    return path
