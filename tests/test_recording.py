"""Recordings (docs/rig.md, Contract 1): a run's episodes written as a rig would record them, and
files that no calibration should read refused in one line."""

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from micropush.rig import recording

ROOT = Path(__file__).resolve().parent.parent


def test_a_run_becomes_one_recording_per_seed(tmp_path):
    run = tmp_path / "run"
    r = subprocess.run([sys.executable, "-m", "micropush.run", "controller=pid", "curve=circle", "eval.episodes=2",
                        "task.max_steps=50", "eval.progress=false", f"hydra.run.dir={run}"], capture_output=True,
                       text=True, cwd=ROOT)
    assert r.returncode == 0, r.stderr[-2000:]
    r = subprocess.run([sys.executable, "-m", "micropush.record", str(run)], capture_output=True, text=True, cwd=ROOT)
    assert r.returncode == 0, r.stderr
    rec, meta = recording.read(run / "recordings" / "seed_0001.parquet")
    trace = pd.read_parquet(run / "trace.parquet").query("seed == 1")
    assert len(rec) == 50 and list(rec.columns[:10]) == list(recording.COLUMNS)
    assert np.array_equal(rec.robot_x.to_numpy(), trace.seen_robot_x.to_numpy())
    # the command sent from a frame on is the next step's, as heading and rolling frequency
    u = trace[["sent_x", "sent_y"]].to_numpy()[1:]
    assert np.allclose(rec.freq.to_numpy()[:-1], np.hypot(u[:, 0], u[:, 1]) / 3.85)
    assert np.allclose(rec.heading.to_numpy()[:-1], np.arctan2(u[:, 1], u[:, 0]))
    assert np.isnan(rec.freq.iloc[-1])
    assert meta["frame_rate"] == pytest.approx(60.0) and meta["seed"] == 1 and meta["channel"]["half_width"] == 200.0


def good() -> pd.DataFrame:
    n = 5
    return pd.DataFrame({"t": np.arange(n) / 24, "frame": np.arange(n), "robot_x": np.zeros(n), "robot_y": np.zeros(n),
                         "cell_x": np.ones(n), "cell_y": np.ones(n), "robot_ok": True, "cell_ok": True,
                         "heading": 0.0, "freq": 1.0})


@pytest.mark.parametrize("edit,names", [
    (lambda d: d.drop(columns=["cell_ok"]), "lacks the column(s) cell_ok"),
    (lambda d: d.assign(t=[0.0, 0.1, 0.1, 0.2, 0.3]), "its t must increase from row to row (row 2"),
    (lambda d: d.assign(robot_x=[0.0, np.nan, 0.0, 0.0, 0.0]), "row 1 has robot_ok true"),
    (lambda d: d.iloc[:0], "it has no rows"),
])
def test_a_recording_no_calibration_should_read_is_refused_in_one_line(tmp_path, edit, names):
    with pytest.raises(recording.RecordingError, match=None) as e:
        recording.write(edit(good()), tmp_path / "r.parquet", {})
    assert names in str(e.value) and "\n" not in str(e.value)
    assert list(tmp_path.iterdir()) == []  # nothing written


def test_a_missed_object_may_have_no_position(tmp_path):
    d = good().assign(cell_x=[1.0, np.nan, 1.0, 1.0, 1.0], cell_ok=[True, False, True, True, True])
    recording.write(d, tmp_path / "r.csv", {"frame_rate": 24.0})
    back, meta = recording.read(tmp_path / "r.csv")
    assert back.cell_ok.tolist() == [True, False, True, True, True] and meta == {"frame_rate": 24.0}
    assert json.loads((tmp_path / "r.json").read_text())["frame_rate"] == 24.0
