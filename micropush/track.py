"""Track the robot and the cell in recorded frames, the same tracker a camera run uses.

    python -m micropush.track FRAMES -o recording.parquet [--px-size 0.345] [--fps 24]
        [--robot-radius 7] [--cell-radius 10] [--locator opencv|trackpy]

FRAMES: a video file (anything OpenCV decodes), a TIFF stack, or a folder of images (PNG, TIFF,
in name order). Writes a recording (docs/rig.md, Contract 1: one row per frame, positions in the
simulator's frame and px, x right and y up from the frame's centre) and its JSON sidecar. The
radii are in simulator px (0.345 um) whatever the camera's px size; a video's own frame rate is
used unless --fps is given (a folder or a TIFF stack: --fps, default the rig's 24).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np
import pandas as pd

from micropush.rig import recording
from micropush.sensing.frames import FramesError, read_frames, video_fps
from micropush.sensing.render import FieldOfView
from micropush.sensing.tracker import LOCATORS, Tracker, frame_region, min_crop

RIG_FPS = 24.0  # the authors' rig's camera (docs/rig.md)
# each numeric option's allowed range (lower exclusive, upper inclusive) and unit; why each bound:
# a camera px beyond 100 um is no microscope's, a radius beyond 1000 px holds no frame a tracker
# reads, an exposure beyond 10 s is no video's, and a crop beyond 4096 px decodes a whole sensor
BOUNDS = {"px_size": (0.0, 100.0, "um per px"), "robot_radius": (0.0, 1000.0, "px"), "cell_radius": (0.0, 1000.0, "px"),
          "fps": (0.0, 10000.0, "Hz"), "exposure": (0.0, 10.0, "s"), "crop": (2.0, 4096.0, "image px")}


def parser() -> argparse.ArgumentParser:
    """The options; their defaults are the shipped config's (conf/simulator/default.yaml and
    conf/sensing/camera.yaml: the radii, the camera's optics and its tracker)."""
    from micropush.config import option_values

    sim, cam = option_values("simulator"), option_values("sensing", "camera")
    p = argparse.ArgumentParser(prog="python -m micropush.track", description=__doc__.split("\n\n")[0])
    p.add_argument("frames", metavar="FRAMES", help="a video, a TIFF stack or a folder of images")
    p.add_argument("-o", "--output", required=True, help="the recording to write (.parquet or .csv)")
    p.add_argument("--px-size", type=float, default=cam["microscope"]["px_size"], help="um per image px (default %(default)s)")
    p.add_argument("--fps", type=float, default=None, help=f"frame rate (Hz; default: the video's, else {RIG_FPS:g})")
    p.add_argument("--robot-radius", type=float, default=sim["robot_radius"], help="a_r in simulator px (default %(default)s)")
    p.add_argument("--cell-radius", type=float, default=sim["cell_radius"], help="a_c in simulator px (default %(default)s)")
    p.add_argument("--locator", choices=LOCATORS, default=cam["locator"])
    p.add_argument("--crop", type=int, default=cam["crop"], help="crop side, image px (default %(default)s)")
    p.add_argument("--robot-depth", type=float, default=cam["robot_depth"], help="(default %(default)s)")
    p.add_argument("--cell-depth", type=float, default=cam["cell_depth"], help="(default %(default)s)")
    p.add_argument("--exposure", type=float, default=cam["microscope"]["exposure"], help="s (default %(default)s)")
    return p


def parse(argv: list[str] | None) -> argparse.Namespace:
    from micropush.config import option_values

    a = parser().parse_args(argv)
    cam = option_values("sensing", "camera")
    a.filter = {k: cam[k] for k in ("search_after", "accel_sigma", "meas_sigma")}  # the camera's Kalman filter
    return a


def check_args(a: argparse.Namespace) -> None:
    """One line per bad option, before anything is read or written."""
    for name, (lo, hi, unit) in BOUNDS.items():
        v = getattr(a, name)
        if v is not None and not (np.isfinite(v) and lo < v <= hi):
            raise ValueError(f"--{name.replace('_', '-')}={v!r} is not allowed: must be in ({lo:g}, {hi:g}] {unit}")
    for name in ("robot_depth", "cell_depth"):  # a fraction of the background's brightness
        v = getattr(a, name)
        if not 0 < v < 1:
            raise ValueError(f"--{name.replace('_', '-')}={v!r} is not allowed: must be in (0, 1)")
    if Path(a.output).suffix not in recording.SUFFIXES:
        raise ValueError(f"-o {a.output!r} is not allowed: a recording is .parquet or .csv")


def track(frames, fps: float, px_size: float, robot_radius: float, cell_radius: float, **tracking) -> pd.DataFrame:
    """The recording's rows of a sequence of greyscale frames."""
    rows = []
    tracker = None
    for k, frame in enumerate(frames):
        if tracker is None:
            fov = FieldOfView(frame.shape[1], frame.shape[0], px_size)
            need = min_crop(cell_radius * fov.scale)
            if tracking["crop"] < need or min(frame.shape) < tracking["crop"]:
                raise ValueError(f"--crop={tracking['crop']} is not allowed with --cell-radius={cell_radius:g} "
                                 f"and frames of {frame.shape[1]}x{frame.shape[0]} px: it must hold the cell "
                                 f"({need:.0f} image px) and fit the frame")
            tracker = Tracker(fov, robot_radius, cell_radius, 1.0 / fps, **tracking)
            shape = frame.shape
            ok = tracker.start(frame)
        elif frame.shape != shape:
            raise FramesError(f"frame {k} is not allowed: {frame.shape[1]}x{frame.shape[0]} px where the first frame "
                              f"is {shape[1]}x{shape[0]} (a recording's frames share one size)")
        else:
            ok = tracker.step(frame_region(frame), lambda f=frame: f)
        p_r, _, p_c, _ = tracker.estimate(0)
        rows.append({"t": k / fps, "frame": k, "robot_x": float(p_r[0]), "robot_y": float(p_r[1]),
                     "cell_x": float(p_c[0]), "cell_y": float(p_c[1]), "robot_ok": bool(ok["robot"]),
                     "cell_ok": bool(ok["cell"]), "heading": np.nan, "freq": np.nan})
    if not rows:
        raise FramesError("FRAMES holds no frame")
    return pd.DataFrame(rows)


def main(argv: list[str] | None = None) -> int:
    a = parse(argv)
    try:
        check_args(a)
        fps = a.fps or video_fps(a.frames) or RIG_FPS
        df = track(read_frames(a.frames), fps, a.px_size, a.robot_radius, a.cell_radius, locator=a.locator,
                   crop=a.crop, robot_depth=a.robot_depth, cell_depth=a.cell_depth, exposure=a.exposure, **a.filter)
        meta = {"px_size_um": a.px_size, "frame_rate": fps, "robot_radius": a.robot_radius,
                "cell_radius": a.cell_radius, "channel": None,
                "source": {"kind": "micropush.track", "frames": str(a.frames), "locator": a.locator}}
        recording.write(df, a.output, meta)
    except (ValueError, FramesError) as e:
        print(f"micropush: error: {e}", file=sys.stderr)
        return 2
    seen = df[["robot_ok", "cell_ok"]].mean()
    print(f"wrote {a.output}: {len(df)} frames at {fps:g} fps, robot found in {seen.robot_ok:.1%}, cell in "
          f"{seen.cell_ok:.1%}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
