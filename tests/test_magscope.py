"""The lab's real MagScope workbooks (tests/data/magscope, MIT, MaxSokolich/MPCExperiments) read
as they are: the per-frame durations, the missed and repeated tracker rows, the robot that leaves
the image, the heading against the recorded motion, every robot named; bad workbooks refused in
one line naming the sheet and column, nothing written."""

import math
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from openpyxl import load_workbook

from micropush.rig import magscope, recording

ROOT = Path(__file__).resolve().parent.parent
DATA = ROOT / "tests" / "data" / "magscope"
SWEEP, IDLE = DATA / "control_action_data.xlsx", DATA / "idle_action_data.xlsx"


def run(*args, cwd=ROOT, timeout=300):
    return subprocess.run([sys.executable, *args], capture_output=True, text=True, cwd=cwd, timeout=timeout)


@pytest.fixture(scope="module")
def sweep():
    return magscope.read_workbook(SWEEP), pd.read_excel(SWEEP, sheet_name=None, engine="openpyxl")


def test_the_real_sweep_is_read_row_for_row(sweep):
    """Every frame of the action sheet once; each robot position the sheet's own (camera px of
    0.345 um, y flipped); the clock the running sum of the Times durations; the tracker's repeated
    rows dropped and the frames they stand for not detected; the robot that left the image a new track."""
    (rows, meta, said), raw = sweep
    acts, rob = raw["Magnetic Field Actions"], raw["Robot 1"]
    assert len(rows) == len(acts) == 11867 and (rows.frame.to_numpy() == acts.Frame.to_numpy()).all()
    assert (np.diff(rows.t) > 0).all()
    first = rob.drop_duplicates("Frame", keep="first").set_index("Frame")
    missing = sorted(set(acts.Frame) - set(first.index))
    assert len(missing) == 111 and int((~rows.robot_ok).sum()) == 111
    assert not rows.set_index("frame").loc[missing, "robot_ok"].any()
    ok = rows[rows.robot_ok].set_index("frame")
    ox, oy = meta["origin_um"]
    x_um = first.loc[ok.index, "Pos X"].to_numpy() * 0.345
    y_um = first.loc[ok.index, "Pos Y"].to_numpy() * 0.345
    assert np.allclose(ok.robot_x, (x_um - ox) / 0.345, atol=1e-9) and np.allclose(ok.robot_y, -(y_um - oy) / 0.345, atol=1e-9)
    clock = np.cumsum(rob.Times.to_numpy())  # the frame's first row's running sum, since the first row
    at = pd.Series(clock - clock[0], index=rob.Frame).groupby(level=0).first()
    assert np.allclose(ok.t, at.loc[ok.index].to_numpy(), atol=1e-9)
    assert rows.t.iloc[-1] == pytest.approx(rob.Times.sum(), rel=0.01)
    assert np.allclose(rows.heading, acts.Alpha) and np.allclose(rows.freq, acts["Rolling Frequency"])
    jump = rows.frame[rows.robot_track.diff() > 0].tolist()
    assert jump == [16782] and rows.robot_track.max() == 1
    text = "\n".join(said)
    for words in ("each frame's duration", "0.345 um/px", "Robot 1, Robot 2", "111 repeated Frame row(s)",
                  "another object", "a time between its neighbours'"):
        assert words in text, words
    recording.check(rows, "sweep")


def test_the_heading_agrees_with_the_recorded_motion(sweep):
    """Alpha is a y-up angle: in the simulator's frame (y flipped) the robot moves along it. Above
    the stuck regime (f > 3 Hz), over frame pairs of one track, the mean cos between the motion
    and the heading is above 0.8; the mirrored heading's is not."""
    (rows, _, _), _ = sweep
    xy = rows[["robot_x", "robot_y"]].to_numpy()
    d = np.diff(xy, axis=0)
    keep = (rows.robot_ok.to_numpy()[1:] & rows.robot_ok.to_numpy()[:-1] & (rows.freq.to_numpy()[:-1] > 3)
            & (np.diff(rows.robot_track.to_numpy()) == 0) & (np.hypot(*d.T) > 0))
    h = rows.heading.to_numpy()[:-1][keep]
    u = d[keep] / np.hypot(*d[keep].T)[:, None]
    assert keep.sum() > 8000
    assert np.mean(u[:, 0] * np.cos(h) + u[:, 1] * np.sin(h)) > 0.8
    assert np.mean(u[:, 0] * np.cos(-h) + u[:, 1] * np.sin(-h)) < 0.2


def test_every_robot_of_the_idle_workbook_is_named_and_each_can_be_imported(tmp_path):
    r = run("-m", "micropush.magscope", "import", str(IDLE), "-o", str(tmp_path / "r1.parquet"))
    assert r.returncode == 0, r.stderr
    assert "Robot 1, Robot 2, Robot 3, Robot 4: Robot 1 imported" in r.stdout
    r = run("-m", "micropush.magscope", "import", str(IDLE), "-o", str(tmp_path / "r3.parquet"), "--robot", "3")
    assert r.returncode == 0, r.stderr
    rows, meta = recording.read(tmp_path / "r3.parquet")
    raw = pd.read_excel(IDLE, sheet_name="Robot 3", engine="openpyxl")
    assert len(rows) == 220 and rows.robot_ok.all() and meta["source"]["robot_sheet"] == "Robot 3"
    assert np.allclose(np.diff(rows.t), raw.Times.to_numpy()[1:], atol=1e-9)  # the durations, summed
    r = run("-m", "micropush.magscope", "import", str(IDLE), "-o", str(tmp_path / "r9.parquet"), "--robot", "9")
    assert r.returncode == 2 and "--robot=9 is not allowed" in r.stderr and "Robot 4" in r.stderr


def test_the_sweep_replays_on_its_own_clock_in_a_workspace_that_holds_it(tmp_path):
    """The real sweep's actions replayed: the workspace widened to the recorded tracks (said), the
    recorded intervals stepped, the clipping by the envelope said; an action-only workbook replays
    from --start."""
    out = tmp_path / "rep.parquet"
    r = run("-m", "micropush.magscope", "replay", str(SWEEP), "-o", str(out))
    assert r.returncode == 0, r.stderr
    assert "workspace widened to half-extent" in r.stdout and "clipped there" in r.stdout
    rep, meta = recording.read(out)
    rows, _, _ = magscope.read_workbook(SWEEP)
    assert np.allclose(rep.t.to_numpy(), rows.t.to_numpy() - rows.t.iloc[0], atol=1e-9)
    assert meta["workspace_half_extent_px"] > 1000 and not rep.cell_ok.any()
    wb = load_workbook(IDLE)
    for name in [s for s in wb.sheetnames if s.startswith("Robot")]:
        del wb[name]
    acts = wb["Magnetic Field Actions"]
    for row in range(2, acts.max_row + 1):  # a 5 Hz field heading up
        acts.cell(row, 7).value = 5.0
        acts.cell(row, 6).value = math.pi / 2
        acts.cell(row, 5).value = math.pi / 2
    wb.save(tmp_path / "actions.xlsx")
    r = run("-m", "micropush.magscope", "replay", str(tmp_path / "actions.xlsx"), "-o", str(tmp_path / "a.parquet"),
            "--start", "10", "-20")
    assert r.returncode == 0, r.stderr
    a, _ = recording.read(tmp_path / "a.parquet")
    assert len(a) == 220 and abs(a.robot_x.iloc[0] - 10) < 2 and a.robot_y.iloc[-1] > a.robot_y.iloc[0] + 100
    r = run("-m", "micropush.magscope", "import", str(tmp_path / "actions.xlsx"), "-o", str(tmp_path / "i.parquet"))
    assert r.returncode == 2 and "no robot sheet" in r.stderr and "action-only workbook is for replay" in r.stderr


def edit(path: Path, sheet: str, column: str, row: int | None, value) -> None:
    """Set one cell (row: the sheet's row, 2 = the first frame; None: every row) or rename a column (value a str
    starting with '=>')."""
    wb = load_workbook(path)
    ws = wb[sheet]
    col = [c.value for c in ws[1]].index(column) + 1
    if isinstance(value, str) and value.startswith("=>"):
        ws.cell(1, col).value = value[2:]
    else:
        for r in ([row] if row else range(2, ws.max_row + 1)):
            ws.cell(r, col).value = value
    wb.save(path)


@pytest.mark.parametrize("args,change,names", [
    ([], ("Robot 1", "Times", 5, 0.0), "column 'Times' is not allowed: it is no clock"),
    ([], ("Robot 1", "Times", 5, -0.04), "holds -0.04 s at row 5"),
    ([], ("Magnetic Field Actions", "Alpha", 7, 9.0), "column 'Alpha' is not allowed: 9 at row 7"),
    ([], ("Magnetic Field Actions", "Rolling Frequency", None, "=>Rolling Frequency (rad/s)"), "its unit 'rad/s'"),
    ([], ("Robot 1", "Pos X", 9, "lost"), "cell C9 (column 'Pos X', row 9) is not allowed: 'lost'"),
    ([], ("Robot 1", "Pos Y", 4, "=A4*2"), "cell D4 (column 'Pos Y', row 4) is not allowed: an empty cell (or a formula"),
    ([], ("Robot 1", "Pos Y", 4, 1e308), "cell D4 (column 'Pos Y', row 4) is not allowed: 1e+308"),
    (["--um-per-px", "0"], None, "--um-per-px=0.0 is not allowed"),
    (["--um-per-px", "nan"], None, "--um-per-px=nan is not allowed"),
    (["--fps", "0.001"], None, "--fps=0.001 is not allowed"),
])
def test_a_bad_workbook_or_option_is_refused_naming_the_sheet_and_column(tmp_path, args, change, names):
    wb = tmp_path / "idle.xlsx"
    shutil.copy(IDLE, wb)
    if change:
        edit(wb, *change)
    r = run("-m", "micropush.magscope", "import", str(wb), "-o", str(tmp_path / "out.parquet"), *args)
    lines = [line for line in r.stderr.splitlines() if line.strip()]
    assert r.returncode == 2 and len(lines) == 1 and names in lines[0], r.stderr
    assert not (tmp_path / "out.parquet").exists() and not (tmp_path / "out.json").exists()


def test_a_workbook_without_the_action_sheet_is_refused(tmp_path):
    wb = load_workbook(IDLE)
    del wb["Magnetic Field Actions"]
    wb.save(tmp_path / "w.xlsx")
    r = run("-m", "micropush.magscope", "import", str(tmp_path / "w.xlsx"), "-o", str(tmp_path / "r.parquet"))
    assert r.returncode == 2 and "lacks the sheet 'Magnetic Field Actions'" in r.stderr
    assert not (tmp_path / "r.parquet").exists()
