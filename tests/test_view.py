"""The episode viewer: stills and animations without a display, the live mode, and (where Xvfb
is installed) the real window."""

import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parent.parent


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory):
    out = tmp_path_factory.mktemp("view") / "run"
    p = subprocess.run([sys.executable, "-m", "micropush.run", "controller=mpc", "curve=circle", "eval.episodes=2",
                        "task.max_steps=150", "eval.progress=false", f"hydra.run.dir={out}"],
                       capture_output=True, text=True, cwd=ROOT, timeout=300)
    assert p.returncode == 0, p.stderr[-2000:]
    return out


def view(*args, env=None):
    return subprocess.run([sys.executable, "-m", "micropush.view", *map(str, args)], capture_output=True, text=True,
                          cwd=ROOT, timeout=300, env=env)


def test_a_still_and_an_animation_of_a_recorded_episode(run_dir, tmp_path):
    from PIL import Image

    still = tmp_path / "still.png"
    p = view(run_dir, "--seed", 1, "--save", still, "--time", 1.0)
    assert p.returncode == 0, p.stderr[-2000:]
    img = np.asarray(Image.open(still).convert("RGB"))
    assert img.shape[0] > 500 and img.std() > 10  # a drawn figure, not a blank canvas
    green = (img[..., 1] > 100) & (img[..., 0] < 120) & (img[..., 2] < 120)
    assert green.sum() > 50  # the cell
    gif = tmp_path / "episode.gif"
    p = view(run_dir, "--save", gif, "--every", 50)
    assert p.returncode == 0, p.stderr[-2000:]
    assert Image.open(gif).n_frames == 3  # steps 0, 50, 100 of the 150
    # piped: the save reports its frames in lines, then the encoding pass
    assert f"saving {gif}: frame 3/3" in p.stderr and f"saving {gif}: done, 3 frames" in p.stderr
    mp4 = tmp_path / "episode.mp4"  # through the bundled ffmpeg (imageio-ffmpeg)
    p = view(run_dir, "--save", mp4, "--every", 50)
    assert p.returncode == 0, p.stderr[-2000:]
    assert mp4.read_bytes()[4:8] == b"ftyp" and f"saving {mp4}: done, 3 frames" in p.stderr
    p = view(run_dir, "--seed", 7, "--save", still)
    assert p.returncode != 0 and "--seed 7 is not in" in p.stderr


def test_the_live_mode_runs_an_episode_from_overrides(tmp_path):
    still = tmp_path / "live.png"
    p = view("controller=pid", "curve=square", "task.max_steps=60", "--save", still)
    assert p.returncode == 0, p.stderr[-2000:]
    assert still.stat().st_size > 20_000
    p = view("controller=pid", "simulator.v_max=-1", "--save", still)
    assert p.returncode != 0 and "simulator.v_max=-1.0 is not allowed" in p.stderr


@pytest.mark.skipif(shutil.which("Xvfb") is None, reason="Xvfb is not installed (apt-get install xvfb)")
def test_the_real_window_opens_under_xvfb_and_draws_a_frame(run_dir, tmp_path):
    display = ":97"
    xvfb = subprocess.Popen(["Xvfb", display, "-screen", "0", "1024x1024x24"], stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL)
    try:
        env = {**os.environ, "DISPLAY": display, "MPLBACKEND": "TkAgg"}
        shot = tmp_path / "window.png"
        code = ("import sys, matplotlib; matplotlib.use('TkAgg'); import matplotlib.pyplot as plt\n"
                "from micropush import view\n"
                "plt.show = lambda *a, **k: None\n"
                f"view.main([{str(run_dir)!r}])\n"
                "fig = plt.gcf(); mgr = fig.canvas.manager; fig.canvas.draw(); fig.canvas.flush_events()\n"
                f"fig.savefig({str(shot)!r}); print(type(mgr).__name__, mgr.window.winfo_ismapped() if hasattr(mgr, 'window') else '')\n")
        p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT, timeout=120, env=env)
        assert p.returncode == 0, p.stderr[-2000:]
        assert "FigureManagerTk" in p.stdout and shot.stat().st_size > 20_000
    finally:
        xvfb.terminate()


@pytest.mark.parametrize("args, named", [(["--save", "/no/such/folder/x.gif"], "no such folder"),
                                         (["--every", "0"], "--every 0"), (["--save", "x.txt"], "suffix"),
                                         (["--time", "-1"], "--time -1.0")])
def test_bad_viewer_arguments_get_one_line(args, named):
    p = subprocess.run([sys.executable, "-m", "micropush.view", *args], capture_output=True, text=True, cwd=ROOT, timeout=120)
    lines = [line for line in p.stderr.splitlines() if line.strip()]
    assert p.returncode == 2 and len(lines) == 1 and named in lines[0], p.stderr


def _scene_of(overrides):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from micropush.config import compose_config
    from micropush.episode_figure import Geometry, Scene

    cfg = compose_config(overrides)
    fig, ax = plt.subplots()
    ref = np.array([[-30.0, -30.0], [30.0, 30.0], [-30.0, -30.0]])
    return fig, Scene(ax, Geometry.from_config(cfg), ref), cfg


def test_the_scene_is_drawn_to_the_runs_own_sizes():
    import pandas as pd

    from micropush.episode_figure import Geometry, SceneError

    fig, scene, cfg = _scene_of(["simulator.robot_radius=5", "simulator.cell_radius=12", "task.reach_radius=3",
                                 "flow.u_max=20", "flow.scale=1.5"])
    assert (scene.robot.radius, scene.cell.radius, scene.reach.radius) == (5.0, 12.0, 3.0)
    assert scene.geo.flow_peak == 30.0 and scene.geo.max_cte == float(cfg.task.max_cte)
    # a study's tidy row (dotted column names) gives the same geometry as the run's config
    row = pd.Series({"simulator.robot_radius": 5.0, "simulator.cell_radius": 12.0, "task.reach_radius": 3.0,
                     "task.max_cte": float(cfg.task.max_cte), "simulator.half_extent": float(cfg.simulator.half_extent),
                     "flow.half_width": 200.0, "flow.centreline_y": 0.0, "flow.axis_deg": 0.0, "flow.u_max": 20.0,
                     "flow.u_min": -10.8, "flow.scale": 1.5, "simulator.dt": float(cfg.simulator.dt)})
    assert Geometry.from_config(row) == scene.geo
    with pytest.raises(SceneError, match="simulator.robot_radius is missing"):
        Geometry.from_config(row.drop("simulator.robot_radius"))


def test_a_saved_frame_is_the_still_of_its_step_and_an_interrupted_save_leaves_no_file(run_dir, tmp_path):
    import matplotlib

    matplotlib.use("Agg")
    from PIL import Image

    from micropush import view
    from micropush.animation import save_frames

    source = view.TraceSource(run_dir, 0)
    viewer = view.Viewer(source, interactive=False)
    gif = tmp_path / "ep.gif"
    view.save(viewer, source, gif, None, 50)
    frames = Image.open(gif)
    frames.seek(2)  # step 100, drawn by blitting the moving artists over the still figure
    blitted = np.asarray(frames.convert("RGB"), dtype=float)
    viewer.seek(100)
    viewer.fig.set_dpi(80)
    viewer.fig.canvas.draw()
    still = np.asarray(viewer.fig.canvas.buffer_rgba())[..., :3].astype(float)
    assert blitted.shape == still.shape
    # the same picture, up to the GIF's 255-colour palette and antialiasing: a body left out of the
    # frame, or drawn in another order, changes about a thousand pixels by more than 80 levels
    assert (np.abs(blitted - still).max(axis=2) > 80).sum() < 200

    def broken(k):
        if k >= 50:
            raise RuntimeError("interrupted")

    out = tmp_path / "broken.gif"
    with pytest.raises(RuntimeError):
        save_frames(viewer.fig, viewer.dynamic(), broken, range(0, 150, 50), out)
    assert list(tmp_path.glob("*broken*")) == []  # neither the file nor its partial copy
