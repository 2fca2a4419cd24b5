"""Frames on disk: what a camera run saves (sensing.save_frames) and what `python -m micropush.track`
reads (a video file, a TIFF stack or a folder of PNG/TIFF images), as greyscale arrays."""

from __future__ import annotations

import os
from collections.abc import Iterator
from pathlib import Path

import cv2
import numpy as np

IMAGE_SUFFIXES = (".png", ".tif", ".tiff", ".bmp", ".jpg", ".jpeg")
# a frame's size bound, checked from its header before anything is decoded: a 16-bit frame of
# 2^24 px is 32 MiB (a lab camera's is 2-5 Mpx); a file claiming 20000x20000 px is refused unread
MAX_PIXELS = 1 << 24
MAX_PAGES = 1_000_000           # a TIFF stack is read page by page; the count bounds the rows only
PAGES_PER_READ = 16             # pages decoded at a time from a stack
# Pillow's image modes of 8- and 16-bit data (grey, palette, colour); 32-bit and float are refused
MODES = {"1": 1, "L": 8, "P": 8, "LA": 8, "RGB": 8, "RGBA": 8, "I;16": 16, "I;16B": 16, "I;16L": 16, "I;16N": 16}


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


def _size(width: float, height: float, what: str) -> None:
    if not (width >= 1 and height >= 1 and width * height <= MAX_PIXELS):
        raise FramesError(f"{what} is not allowed: it claims {width:.0f}x{height:.0f} px, at most {MAX_PIXELS} px "
                          "a frame (checked from its header, before decoding)")


def image_header(path: Path) -> int:
    """Check an image file from its header alone (size, bit depth, pages); returns its page count.
    FramesError, one line naming the file, for what is refused."""
    from PIL import Image, UnidentifiedImageError

    if not path.is_file():
        raise FramesError(f"{str(path)!r} is not allowed: not a regular file (a FIFO or device would never end)")
    try:
        with Image.open(path) as im:  # reads the header; decodes nothing
            _size(im.size[0], im.size[1], repr(str(path)))
            if im.mode not in MODES:
                raise FramesError(f"{str(path)!r} is not allowed: image mode {im.mode} (bit depth beyond 16 or floating "
                                  "point); frames are 8- or 16-bit")
            pages = int(getattr(im, "n_frames", 1))
    except (UnidentifiedImageError, OSError, SyntaxError) as e:
        raise FramesError(f"{str(path)!r} is not allowed: not a readable image ({type(e).__name__})") from None
    except Image.DecompressionBombError:
        raise FramesError(f"{str(path)!r} is not allowed: it claims more than {MAX_PIXELS} px a frame (checked from "
                          "its header, before decoding)") from None
    if pages > MAX_PAGES:
        raise FramesError(f"{str(path)!r} is not allowed: {pages} pages, at most {MAX_PAGES}")
    return pages


def read_frames(source: str | os.PathLike) -> Iterator[np.ndarray]:
    """Greyscale frames of a folder of images (in name order), a (multi-page) TIFF, or a video; each
    file checked from its header before it is decoded, a stack decoded a few pages at a time."""
    path = Path(source)
    if not path.exists():
        raise FramesError(f"FRAMES={str(source)!r} is not allowed: no such file or folder")
    if path.is_dir():
        files = sorted(p for p in path.iterdir() if p.suffix.lower() in IMAGE_SUFFIXES)
        if not files:
            raise FramesError(f"FRAMES={str(source)!r} is not allowed: the folder holds no image "
                              f"({', '.join(IMAGE_SUFFIXES)})")
        for f in files:
            image_header(f)
            img = cv2.imread(str(f), cv2.IMREAD_ANYDEPTH | cv2.IMREAD_GRAYSCALE)
            if img is None:
                raise FramesError(f"{f}: not a readable image")
            yield img
        return
    if not path.is_file():
        raise FramesError(f"FRAMES={str(source)!r} is not allowed: not a regular file or folder (a FIFO or device "
                          "would never end)")
    if path.suffix.lower() in (".tif", ".tiff"):
        pages = image_header(path)
        for start in range(0, pages, PAGES_PER_READ):
            ok, chunk = cv2.imreadmulti(str(path), start, min(PAGES_PER_READ, pages - start),
                                        flags=cv2.IMREAD_ANYDEPTH | cv2.IMREAD_GRAYSCALE)
            if not ok or not chunk:
                raise FramesError(f"FRAMES={str(source)!r} is not allowed: page {start} of the TIFF cannot be decoded")
            yield from (_grey(p) for p in chunk)
        return
    if path.suffix.lower() in IMAGE_SUFFIXES:
        raise FramesError(f"FRAMES={str(source)!r} is not allowed: one image is not a recording (a folder of images, "
                          "a TIFF stack or a video)")
    video = cv2.VideoCapture(str(path))
    try:
        if not video.isOpened():
            raise FramesError(f"FRAMES={str(source)!r} is not allowed: not a readable video, TIFF or image folder")
        _size(video.get(cv2.CAP_PROP_FRAME_WIDTH), video.get(cv2.CAP_PROP_FRAME_HEIGHT), f"FRAMES={str(source)!r}")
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
