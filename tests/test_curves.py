"""Curves: the parametric families and curves from files (resampling, units, fitting, errors)."""

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from conftest import make_controller, make_sim, make_task

from micropush.config import make
from micropush.task import curves

ROOT = Path(__file__).resolve().parent.parent
KIDNEY = ROOT / "tests" / "data" / "kidney.csv"


def spacing(w):
    return np.hypot(*np.diff(np.vstack([w, w[:1]]), axis=0).T)


def from_file(path, **kw):
    """curve=file's values (conf/curve/file.yaml) on `path`, with `kw` replacing them."""
    return make("curve", "file", path=str(path), **kw)


@pytest.mark.parametrize("build", [lambda: curves.ellipse(140, 100, 50), lambda: curves.lemniscate(140, 90),
                                   lambda: curves.rose(140, 5, 90, 0.5), lambda: curves.rounded_polygon(140, 3, 90, 20),
                                   lambda: from_file(KIDNEY)])
def test_families_are_closed_and_equally_spaced_by_arc_length(build):
    w = build()
    assert w.shape == (140, 2) and np.isfinite(w).all()
    d = spacing(w)
    assert d.std() / d.mean() < 0.02  # arc-length resampling (chords of a curved path vary a little)


def test_family_shapes():
    e = curves.ellipse(140, 100, 50)
    assert np.abs(e[:, 0]).max() == pytest.approx(100, rel=1e-3) and np.abs(e[:, 1]).max() == pytest.approx(50, rel=1e-2)
    r = curves.rose(700, 5, 90, 0.5)
    radius = np.hypot(*r.T)
    assert radius.max() == pytest.approx(90, rel=1e-3) and radius.min() == pytest.approx(45, rel=1e-2)
    p = curves.rounded_polygon(300, 3, 90, 20)
    assert np.hypot(*p.T).max() < 90  # the corners are cut
    with pytest.raises(ValueError, match="curve.corner_radius=60"):
        curves.rounded_polygon(140, 3, 90, 60)


def test_a_file_curve_in_micrometres_centred_and_fitted(tmp_path):
    px = from_file(KIDNEY)
    um = tmp_path / "um.npy"
    np.save(um, np.loadtxt(KIDNEY, delimiter=",", skiprows=2) * 0.345 + 40.0)
    w = from_file(um, units="um", centre=True)
    assert np.allclose(w, px - (px.min(0) + px.max(0)) / 2 + (w.min(0) + w.max(0)) / 2, atol=0.05)
    fitted = from_file(KIDNEY, centre=True, fit=50.0)
    assert np.max(fitted.max(0) - fitted.min(0)) / 2 == pytest.approx(50.0, rel=0.02)


BAD = [
    ("missing.csv", None, "no such file"),
    ("words.csv", "x,y\n1,2\nthree,4\n5,6\n", "unreadable or non-numeric rows"),
    ("two.csv", "1,1\n2,2\n1,1\n", "fewer than 3 distinct points"),
    ("nan.csv", "0,0\n10,0\nnan,5\n0,10\n", "NaN or infinite"),
    ("one_column.csv", "1\n2\n3\n", "need two columns"),
]


@pytest.mark.parametrize("name,text,message", BAD)
def test_bad_curve_files_fail_in_one_line_naming_the_file(tmp_path, name, text, message):
    path = tmp_path / name
    if text is not None:
        path.write_text(text)
    with pytest.raises(ValueError, match=message) as e:
        from_file(path)
    assert name in str(e.value) and "\n" not in str(e.value)


def test_curve_files_through_the_entry_point(tmp_path):
    run = lambda *a: subprocess.run([sys.executable, "-m", "micropush.run", "controller=pid", "eval.episodes=1",  # noqa: E731
                                     "task.max_steps=50", "eval.progress=false", *a], capture_output=True, text=True,
                                    cwd=ROOT, timeout=300)
    p = run("curve=file", f"curve.path={KIDNEY}", f"hydra.run.dir={tmp_path}/ok")
    assert p.returncode == 0, p.stderr[-2000:]
    assert (tmp_path / "ok" / "episodes.csv").exists()
    big = tmp_path / "big.csv"
    big.write_text("\n".join(f"{300 * np.cos(t):.2f},{300 * np.sin(t):.2f}" for t in np.linspace(0, 6.2, 50)))
    for args, message in (([f"curve.path={big}"], "beyond the"), ([f"curve.path={tmp_path}/none.csv"], "no such file"),
                          (["curve.path=" + str(big), "curve.units=inch"], "curve.units='inch' is not allowed")):
        p = run("curve=file", *args, f"hydra.run.dir={tmp_path}/bad")
        lines = [line for line in p.stderr.splitlines() if line.strip()]
        assert p.returncode != 0 and len(lines) == 1 and message in lines[0], p.stderr
        assert not (tmp_path / "bad" / "episodes.csv").exists()


def test_an_open_curve_ends_at_its_last_waypoint(tmp_path):
    from micropush.rollout import run_episode
    from micropush.task.waypoints import WaypointTracker

    arc = tmp_path / "arc.csv"
    t = np.linspace(0, np.pi, 40)
    arc.write_text("x,y\n" + "\n".join(f"{80 * np.cos(s):.3f},{80 * np.sin(s):.3f}" for s in t))
    w = from_file(arc, n_waypoints=50, closed=False)
    assert np.allclose(w[0], (80, 0), atol=1e-3) and np.allclose(w[-1], (-80, 0), atol=1e-3)  # both ends kept
    tr = WaypointTracker(w, 2.0, closed=False)
    tr.reset(1)
    assert tr.target == 49 and np.allclose(tr.tangents[-1], tr.tangents[-2])
    for controller in (make_controller("pid"), make_controller("mpc")):
        task = make_task(make_sim(flow=make("flow", "none")), w, closed=False)
        row, trace = run_episode(task, controller, seed=0)
        assert row["outcome"] == "success" and row["progress"] == 1.0
        assert trace["waypoint"].max() == 49  # no wrap-around to the start
        assert np.hypot(trace["cell_x"][-1] + 80, trace["cell_y"][-1]) <= 2.0 + 1e-9  # ends on the last waypoint


def test_curve_files_sweep_each_into_a_directory_named_for_its_file(tmp_path):
    (tmp_path / "a.csv").write_text("x,y\n0,0\n50,0\n50,50\n0,50\n")
    (tmp_path / "b.csv").write_text("x,y\n0,0\n80,0\n40,60\n")
    p = subprocess.run([sys.executable, "-m", "micropush.run", "-m", "controller=pid", "curve=file",
                        f"curve.path={tmp_path / 'a.csv'},{tmp_path / 'b.csv'}", "curve.n_waypoints=40", "eval.episodes=1", "task.max_steps=20",
                        "eval.trace=false", f"hydra.sweep.dir={tmp_path / 'sweep'}"], cwd=ROOT, capture_output=True,
                       text=True, timeout=300)
    assert p.returncode == 0, p.stderr[-2000:]
    assert sorted(d.name for d in (tmp_path / "sweep").iterdir() if d.is_dir()) == ["0_pid_file-a", "1_pid_file-b"]
