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
