"""Frames on disk: what a camera run saves (sensing.save_frames) and what `python -m micropush.track`
reads (a video file, a TIFF stack or a folder of PNG/TIFF images), as greyscale arrays."""

from __future__ import annotations

import os
from collections.abc import Iterator
from pathlib import Path

import cv2
import numpy as np

IMAGE_SUFFIXES = (".png", ".tif", ".tiff", ".bmp", ".jpg", ".jpeg")


class FramesError(ValueError):
    """Frames that cannot be read; the message is one line."""


def write_frames(frames: list[np.ndarray], folder: str | os.PathLike) -> Path:
    """Each frame as `frame_<k>.png` (8- or 16-bit greyscale, lossless) in `folder`."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    for k, frame in enumerate(frames):
        if not cv2.imwrite(str(folder / f"frame_{k:05d}.png"), frame):
            raise FramesError(f"{folder}: frame {k} could not be written")
    return folder


def _grey(img: np.ndarray) -> np.ndarray:
    if img.ndim == 3:
        return cv2.cvtColor(img, cv2.COLOR_BGR2GRAY if img.shape[2] == 3 else cv2.COLOR_BGRA2GRAY)
    return img


def read_frames(source: str | os.PathLike) -> Iterator[np.ndarray]:
    """Greyscale frames of a folder of images (in name order), a (multi-page) TIFF, or a video."""
    path = Path(source)
    if not path.exists():
        raise FramesError(f"FRAMES={str(source)!r} is not allowed: no such file or folder")
    if path.is_dir():
        files = sorted(p for p in path.iterdir() if p.suffix.lower() in IMAGE_SUFFIXES)
        if not files:
            raise FramesError(f"FRAMES={str(source)!r} is not allowed: the folder holds no image "
                              f"({', '.join(IMAGE_SUFFIXES)})")
        for f in files:
            img = cv2.imread(str(f), cv2.IMREAD_ANYDEPTH | cv2.IMREAD_GRAYSCALE)
            if img is None:
                raise FramesError(f"{f}: not a readable image")
            yield img
        return
    if path.suffix.lower() in (".tif", ".tiff"):
        ok, pages = cv2.imreadmulti(str(path), flags=cv2.IMREAD_ANYDEPTH | cv2.IMREAD_GRAYSCALE)
        if not ok or not pages:
            raise FramesError(f"FRAMES={str(source)!r} is not allowed: not a readable TIFF")
        yield from (_grey(p) for p in pages)
        return
    video = cv2.VideoCapture(str(path))
    try:
        if not video.isOpened():
            raise FramesError(f"FRAMES={str(source)!r} is not allowed: not a readable video, TIFF or image folder")
        n = 0
        while True:
            ok, img = video.read()
            if not ok:
                break
            n += 1
            yield _grey(img)
        if n == 0:
            raise FramesError(f"FRAMES={str(source)!r} is not allowed: the video has no frame that can be decoded")
    finally:
        video.release()


def video_fps(source: str | os.PathLike) -> float | None:
    """A video's frame rate as its container states it (Hz), or None."""
    path = Path(source)
    if path.is_dir() or path.suffix.lower() in (".tif", ".tiff"):
        return None
    video = cv2.VideoCapture(str(path))
    fps = video.get(cv2.CAP_PROP_FPS) if video.isOpened() else 0.0
    video.release()
    return float(fps) if fps and np.isfinite(fps) and fps > 0 else None
