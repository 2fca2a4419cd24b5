"""The camera in the loop: rendered frames with known positions through the real tracker (OpenCV,
trackpy), the recorded-frames CLI on PNG folders, TIFF stacks and videos, and camera runs."""

import json
import subprocess
import sys
from pathlib import Path

import cv2
import numpy as np
import pandas as pd
import pytest

from micropush.build import build_controller, build_task
from micropush.config import compose_config, make
from micropush.sensing.tracker import Tracker, frame_region

ROOT = Path(__file__).resolve().parent.parent


class Plant:  # what the sensing reads of a plant
    dt, robot_radius, cell_radius = 1.0 / 60.0, 7.0, 10.0


def push_path(n=300, speed=40.0, seed=0):
    """A robot pushing the cell in contact along a wavy line (true px per frame)."""
    rng = np.random.default_rng(seed)
    rx, ry = -80.0, 5.0
    out = []
    for k in range(n):
        heading = 0.4 * np.sin(k / 40.0)
        rx += speed / 60.0 * np.cos(heading)
        ry += speed / 60.0 * np.sin(heading)
        gap = 0.05 + 0.1 * rng.random()
        out.append((rx, ry, rx + (17.0 + gap) * np.cos(heading), ry + (17.0 + gap) * np.sin(heading)))
    return out


def run_camera(path, locator="opencv", drop_frames=(), **kw):
    cam = make("sensing", "camera", locator=locator, **kw)
    cam.reset(np.random.default_rng(1), Plant)
    seen = []
    for k, p in enumerate(path):
        if k in drop_frames:
            cam.drop = 1.0
        else:
            cam.drop = 0.0
        seen.append(cam.measure(*p, first=(k == 0)))
    return seen


def errors(path, seen, skip=5):
    er = np.array([np.hypot(s.p_r[0] - p[0], s.p_r[1] - p[1]) for p, s in zip(path, seen)])[skip:]
    ec = np.array([np.hypot(s.p_c[0] - p[2], s.p_c[1] - p[3]) for p, s in zip(path, seen)])[skip:]
    return er, ec


def test_the_tracker_is_accurate_through_an_episode_of_contact():
    path = push_path()
    er, ec = errors(path, run_camera(path))
    assert np.median(er) <= 0.15 and er.max() <= 0.5, (np.median(er), er.max())
    assert np.median(ec) <= 0.5 and ec.max() <= 1.0, (np.median(ec), ec.max())
    # no identity swap: each estimate stays far nearer its own object than the other (17 px apart)
    assert er.max() < 8.5 and ec.max() < 8.5


def test_trackpy_locates_too():
    path = push_path(120)
    er, ec = errors(path, run_camera(path, locator="trackpy"))
    assert np.median(er) <= 0.3 and np.median(ec) <= 0.5


def test_a_ten_frame_dropout_is_recovered_within_three_frames():
    path = push_path(200)
    seen = run_camera(path, drop_frames=range(100, 110))
    assert not any(s.robot_ok or s.cell_ok for s in seen[100:110])  # the filter bridges them
    er, ec = errors(path, seen, skip=0)
    assert max(er[113:].max(), ec[113:].max()) <= 0.5, (er[110:116], ec[110:116])
    assert all(s.robot_ok and s.cell_ok for s in seen[110:113])


def test_a_lost_object_is_found_again_by_a_whole_frame_search():
    path = push_path(80)
    cam = make("sensing", "camera", search_after=2)
    cam.reset(np.random.default_rng(1), Plant)
    for k, p in enumerate(path[:40]):
        cam.measure(*p, first=(k == 0))
    cam.tracker._kf["robot"].x[:2] += 60.0  # the filter lost the robot: its crop holds nothing
    oks = [cam.measure(*p).robot_ok for p in path[40:46]]
    assert not oks[0] and any(oks[1:4])
    s = cam.measure(*path[46])
    assert np.hypot(s.p_r[0] - path[46][0], s.p_r[1] - path[46][1]) < 1.0


def test_a_region_renders_the_same_pixels_as_the_whole_frame():
    ms = make("sensing", "camera").microscope
    ms.reset(np.random.default_rng(3))
    scene = {"robot": [(10.3, -4.2)] * 3, "cell": [(28.0, -4.0)] * 3, "robot_radius": 7.0, "cell_radius": 10.0}
    params = ms.frame_params(0.5)
    whole = ms.render(scene, params)
    assert whole.shape == (480, 640) and whole.dtype == np.uint8
    assert np.array_equal(ms.render(scene, params, (200, 260, 300, 380)), whole[200:260, 300:380])


def test_the_track_cli_reads_saved_frames_tiff_stacks_and_videos(tmp_path):
    run = tmp_path / "run"
    r = subprocess.run([sys.executable, "-m", "micropush.run", "controller=pid", "curve=circle", "sensing=camera",
                        "sensing.save_frames=true", "eval.episodes=1", "task.max_steps=60", "eval.progress=false",
                        f"hydra.run.dir={run}"], capture_output=True, text=True, cwd=ROOT)
    assert r.returncode == 0, r.stderr[-2000:]
    trace = pd.read_parquet(run / "trace.parquet")
    for col in ("robot_x", "seen_robot_x", "cell_y", "seen_cell_y", "robot_ok", "cell_ok"):
        assert col in trace
    frames = sorted((run / "frames" / "seed_0000").glob("frame_*.png"))
    assert len(frames) == 61  # the reset's frame and one per step
    out = tmp_path / "rec.parquet"
    r = subprocess.run([sys.executable, "-m", "micropush.track", str(frames[0].parent), "-o", str(out), "--fps", "60"],
                       capture_output=True, text=True, cwd=ROOT)
    assert r.returncode == 0, r.stderr
    rec = pd.read_parquet(out)
    assert list(rec.columns[:10]) == ["t", "frame", "robot_x", "robot_y", "cell_x", "cell_y", "robot_ok", "cell_ok",
                                      "heading", "freq"]
    # the same tracker on the same frames: the positions the run's controller saw
    assert np.allclose(rec.robot_x.to_numpy()[1:], trace.seen_robot_x.to_numpy(), atol=1e-9)
    assert np.allclose(rec.cell_y.to_numpy()[1:], trace.seen_cell_y.to_numpy(), atol=1e-9)
    meta = json.loads(out.with_suffix(".json").read_text())
    assert meta["px_size_um"] == 0.345 and meta["frame_rate"] == 60.0
    images = [cv2.imread(str(f), cv2.IMREAD_GRAYSCALE) for f in frames]
    tiff = tmp_path / "stack.tif"
    assert cv2.imwritemulti(str(tiff), images)
    r = subprocess.run([sys.executable, "-m", "micropush.track", str(tiff), "-o", str(tmp_path / "t.csv"), "--fps", "60"],
                       capture_output=True, text=True, cwd=ROOT)
    assert r.returncode == 0, r.stderr
    assert np.allclose(pd.read_csv(tmp_path / "t.csv").robot_x, rec.robot_x, atol=1e-6)
    video = tmp_path / "clip.avi"
    writer = cv2.VideoWriter(str(video), cv2.VideoWriter_fourcc(*"MJPG"), 24.0, (640, 480), isColor=False)
    for img in images:
        writer.write(img)
    writer.release()
    r = subprocess.run([sys.executable, "-m", "micropush.track", str(video), "-o", str(tmp_path / "v.parquet")],
                       capture_output=True, text=True, cwd=ROOT)
    assert r.returncode == 0, r.stderr
    v = pd.read_parquet(tmp_path / "v.parquet")
    assert len(v) == 61 and v.t.iloc[1] == pytest.approx(1 / 24)  # the container's frame rate
    assert np.abs(v.robot_x - rec.robot_x).max() < 0.5  # JPEG-compressed frames, the same positions


@pytest.mark.parametrize("args,names", [
    (["missing_folder", "-o", "r.parquet"], "FRAMES='missing_folder'"),
    (["notavideo.avi", "-o", "r.parquet"], "notavideo.avi"),
    (["frames", "-o", "r.txt"], "-o 'r.txt'"),
    (["frames", "-o", "r.parquet", "--cell-radius", "-1"], "--cell-radius=-1.0"),
    (["frames", "-o", "r.parquet", "--crop", "12"], "--crop=12"),
    (["frames", "-o", "r.parquet", "--px-size", "1e300"], "--px-size=1e+300"),
    (["frames", "-o", "r.parquet", "--exposure", "inf"], "--exposure=inf"),
    (["frames", "-o", "r.parquet", "--robot-radius", "nan"], "--robot-radius=nan"),
])
def test_the_track_cli_refuses_bad_input_in_one_line(tmp_path, args, names):
    (tmp_path / "notavideo.avi").write_text("not a video")
    (tmp_path / "frames").mkdir()
    ms = make("sensing", "camera").microscope
    ms.reset(np.random.default_rng(0))
    scene = {"robot": [(0.0, 0.0)], "cell": [(40.0, 0.0)], "robot_radius": 7.0, "cell_radius": 10.0}
    cv2.imwrite(str(tmp_path / "frames" / "f0.png"), ms.render(scene, ms.frame_params(0.0)))
    before = sorted(p.name for p in tmp_path.rglob("*"))
    r = subprocess.run([sys.executable, "-m", "micropush.track", *args], capture_output=True, text=True, cwd=tmp_path)
    assert r.returncode == 2
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and names in lines[0], r.stderr
    assert sorted(p.name for p in tmp_path.rglob("*")) == before  # nothing written


def _png_claiming(path: Path, width: int, height: int) -> None:
    """A small PNG whose header claims width x height px (its IHDR rewritten, CRC fixed)."""
    import struct
    import zlib

    assert cv2.imwrite(str(path), np.zeros((4, 4), np.uint8))
    raw = bytearray(path.read_bytes())
    ihdr = raw.index(b"IHDR")
    raw[ihdr + 4: ihdr + 12] = struct.pack(">II", width, height)
    raw[ihdr + 17: ihdr + 21] = struct.pack(">I", zlib.crc32(bytes(raw[ihdr: ihdr + 17])))
    path.write_bytes(bytes(raw))


def test_frames_are_checked_from_their_header_and_share_one_size(tmp_path):
    """A PNG claiming 20000x20000 px is refused before it is decoded, a FIFO is refused rather than
    read for ever, and a frame of another size than the first is refused, each in one line."""
    import os

    from micropush.sensing.frames import MAX_PIXELS, FramesError, read_frames

    big = tmp_path / "big"
    big.mkdir()
    _png_claiming(big / "f0.png", 20000, 20000)
    assert 20000 * 20000 > MAX_PIXELS
    with pytest.raises(FramesError, match=f"claims more than {MAX_PIXELS} px"):
        next(read_frames(big))
    _png_claiming(big / "f0.png", 5000, 5000)  # below Pillow's own bomb limit: our bound
    with pytest.raises(FramesError, match="claims 5000x5000 px"):
        next(read_frames(big))
    fifo = tmp_path / "pipe.avi"
    os.mkfifo(fifo)
    with pytest.raises(FramesError, match="not a regular file"):
        next(read_frames(fifo))
    mixed = tmp_path / "mixed"
    mixed.mkdir()
    ms = make("sensing", "camera").microscope
    ms.reset(np.random.default_rng(0))
    scene = {"robot": [(0.0, 0.0)], "cell": [(40.0, 0.0)], "robot_radius": 7.0, "cell_radius": 10.0}
    img = ms.render(scene, ms.frame_params(0.0))
    cv2.imwrite(str(mixed / "f0.png"), img)
    cv2.imwrite(str(mixed / "f1.png"), img[:-8, :-8])
    out = tmp_path / "m.parquet"
    r = subprocess.run([sys.executable, "-m", "micropush.track", str(mixed), "-o", str(out), "--fps", "24"],
                       capture_output=True, text=True, cwd=ROOT, timeout=120)
    assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1, r.stderr
    assert "frame 1 is not allowed" in r.stderr and "632x472" in r.stderr
    assert not out.exists()


def test_below_the_control_rate_the_controller_runs_at_the_frame_rate():
    cfg = compose_config(["sensing=camera", "sensing.frame_rate=24", "controller=pid"])
    task = build_task(cfg)
    assert task.plant.dt == pytest.approx(1 / 24) and task.plant.n_sub == 10
    assert task.max_steps == 1200  # the same 50 s as 3000 steps at 60 Hz
    assert build_controller(cfg).dt == pytest.approx(1 / 24)
    state = build_task(compose_config(["controller=pid"]))
    assert state.plant.dt == pytest.approx(1 / 60) and state.max_steps == 3000


def test_state_sensing_is_the_simulators_own():
    task = build_task(compose_config(["controller=pid"]))
    assert type(task.plant.sensing).__name__ == "StateSensing" and task.plant.sensing.sigma_p == 0.25


def test_a_tracker_on_frames_without_the_objects_says_so():
    frame = np.full((480, 640), 190, np.uint8)
    cam = make("sensing", "camera")
    tracker = Tracker(cam.microscope, 7.0, 10.0, 1 / 24, exposure=cam.microscope.exposure, **cam.tracking)
    with pytest.raises(ValueError, match="the robot is not in the first frame"):
        tracker.start(frame)
    assert frame_region(frame)((-5, 10, 630, 700)).shape == (10, 10)
