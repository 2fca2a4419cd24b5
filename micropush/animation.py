"""Saving an episode's animation frame by frame: memory stays flat in the episode's length, and a
save shows its progress.

`save_frames` draws the figure's still parts once and, for each frame, only the artists that move
(blitting), then hands the pixels to a sink that writes them into the file at once: `GifFrames`
(Pillow's GIF encoder, each frame with its own 255-colour palette, GIF's local colour table) or
`Mp4Frames` (imageio-ffmpeg's bundled ffmpeg). matplotlib's PillowWriter instead keeps every frame
until the end (about 1.2 GB for a 450-frame episode of the viewer), and its FuncAnimation draws the
whole figure twice a frame.
"""

from __future__ import annotations

import sys
import time
from collections.abc import Callable, Iterable
from pathlib import Path

import numpy as np


class NoEncoder(RuntimeError):
    """No ffmpeg for an MP4: the message is one line."""


class GifFrames:
    """A looping GIF at `fps`, written frame by frame."""

    def __init__(self, path: Path, fps: int):
        self.file, self.duration, self.frames = open(path, "wb"), int(round(1000 / fps)), 0

    def add(self, rgba: np.ndarray) -> None:
        from PIL import GifImagePlugin, Image

        frame = Image.fromarray(np.ascontiguousarray(rgba[..., :3])).quantize(colors=255)
        if self.frames == 0:  # the screen size, the loop, the first frame's palette as the global one
            header, _ = GifImagePlugin.getheader(frame, info={"loop": 0, "duration": self.duration})
            self.file.write(b"".join(header))
        for chunk in GifImagePlugin.getdata(frame, duration=self.duration, include_color_table=True):
            self.file.write(chunk)
        self.frames += 1

    def close(self) -> None:
        if not self.file.closed:
            self.file.write(b";")  # the GIF trailer
            self.file.close()


class Mp4Frames:
    """An H.264 MP4 at `fps` through imageio-ffmpeg's bundled ffmpeg, fed frame by frame."""

    def __init__(self, path: Path, fps: int):
        try:
            import imageio_ffmpeg

            imageio_ffmpeg.get_ffmpeg_exe()
        except (ImportError, RuntimeError):
            raise NoEncoder("an .mp4 needs ffmpeg: pip install imageio-ffmpeg, or save a .gif") from None
        self.path, self.fps, self.writer = path, fps, None

    def add(self, rgba: np.ndarray) -> None:
        if self.writer is None:
            import imageio_ffmpeg

            h, w = rgba.shape[:2]
            # yuv420p needs even sides: ffmpeg pads to a multiple of 2, not of its default 16
            self.writer = imageio_ffmpeg.write_frames(str(self.path), (w, h), pix_fmt_in="rgba", fps=self.fps,
                                                      macro_block_size=2, ffmpeg_log_level="error")
            self.writer.send(None)
        self.writer.send(np.ascontiguousarray(rgba))

    def close(self) -> None:
        if self.writer is not None:
            self.writer.close()
            self.writer = None


def frame_sink(path: Path, fps: int):
    """The writer for `path`'s suffix (.gif or .mp4)."""
    return GifFrames(path, fps) if Path(path).suffix.lower() == ".gif" else Mp4Frames(path, fps)


class Blit:
    """The figure's still parts drawn once; each `draw()` puts them back and draws only the moving
    artists over them, in the order (zorder) a full draw would give them. `close()` ends it."""

    def __init__(self, fig, moving: list):
        self.fig, self.moving = fig, sorted(moving, key=lambda a: a.get_zorder())
        for artist in self.moving:
            artist.set_animated(True)
        fig.canvas.draw()
        self.background = fig.canvas.copy_from_bbox(fig.bbox)

    def draw(self) -> None:
        self.fig.canvas.restore_region(self.background)
        for artist in self.moving:
            artist.axes.draw_artist(artist)

    def close(self) -> None:
        for artist in self.moving:
            artist.set_animated(False)


def save_frames(fig, moving: list, show: Callable[[int], None], frames: Iterable[int], path: Path, fps: int = 15,
                dpi: float = 80) -> int:
    """Write one frame per element of `frames` into `path` (.gif or .mp4); the number written.

    `show(k)` moves `moving` (the artists that change) to frame k; everything else in `fig` is drawn
    once. Needs a canvas that blits (Agg: `matplotlib.use("Agg")` before pyplot is imported).
    """
    frames, path = list(frames), Path(path)
    part = path.with_name(f".{path.stem}.part{path.suffix}")  # the file appears only when it is whole
    sink = frame_sink(part, fps)  # before anything is drawn: a missing encoder costs no time
    fig.set_dpi(dpi)
    blit = Blit(fig, moving)
    try:
        with SaveProgress(path, len(frames)) as progress:
            for i, k in enumerate(frames):
                show(k)
                blit.draw()
                sink.add(np.asarray(fig.canvas.buffer_rgba()))
                progress(i)
        sink.close()  # complete before it takes the file's name
        part.replace(path)
    finally:
        sink.close()
        part.unlink(missing_ok=True)
        blit.close()
    return len(frames)


class SaveProgress:
    """Progress of an animation being saved: a bar on a terminal, else a line every 10% of the
    frames, then one when the file is complete."""

    def __init__(self, path: Path, total: int):
        from tqdm import tqdm

        self.path, self.total, self.start = Path(path), int(total), time.perf_counter()
        self.bar = tqdm(total=self.total, desc=f"saving {self.path.name}", unit="frame", file=sys.stderr, disable=None)
        self.every = max(1, self.total // 10)

    def __call__(self, i: int, n: int | None = None) -> None:
        self.bar.update(1)
        done = i + 1
        if self.bar.disable and (done % self.every == 0 or done == self.total):
            print(f"saving {self.path}: frame {done}/{self.total}, {time.perf_counter() - self.start:.0f} s",
                  file=sys.stderr, flush=True)

    def __enter__(self) -> "SaveProgress":
        return self

    def __exit__(self, *exc) -> None:
        self.bar.close()
        if exc[0] is None:
            print(f"saving {self.path}: done, {self.total} frames in {time.perf_counter() - self.start:.0f} s",
                  file=sys.stderr, flush=True)
