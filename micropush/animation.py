"""Saving an animation frame by frame: a GIF writer whose memory stays flat in the episode's
length, and the progress a save prints.

matplotlib's PillowWriter keeps every frame as an RGBA image until the end (about 1.2 GB for a
450-frame episode of the viewer); `GifStream` writes each frame into the file as it is drawn,
with its own 255-colour palette (GIF's local colour table), so only one frame is ever held.
"""

from __future__ import annotations

import sys
import time
from io import BytesIO
from pathlib import Path

from matplotlib.animation import AbstractMovieWriter


class GifStream(AbstractMovieWriter):
    """A looping GIF, written frame by frame (matplotlib's writer interface: `anim.save(path,
    writer=GifStream(fps=15))`)."""

    def setup(self, fig, outfile, dpi=None):
        super().setup(fig, outfile, dpi=dpi)
        self._file = open(outfile, "wb")
        self._frames = 0

    def grab_frame(self, **savefig_kwargs):
        from PIL import GifImagePlugin, Image

        buf = BytesIO()
        self.fig.savefig(buf, **{**savefig_kwargs, "format": "rgba", "dpi": self.dpi})
        rgba = Image.frombuffer("RGBA", self.frame_size, buf.getbuffer(), "raw", "RGBA", 0, 1)
        frame = rgba.convert("RGB").quantize(colors=255)
        duration = int(round(1000 / self.fps))
        if self._frames == 0:  # the screen size, the loop, the first frame's palette as the global one
            header, _ = GifImagePlugin.getheader(frame, info={"loop": 0, "duration": duration})
            self._file.write(b"".join(header))
        for chunk in GifImagePlugin.getdata(frame, duration=duration, include_color_table=True):
            self._file.write(chunk)
        self._frames += 1

    def finish(self):
        self._file.write(b";")  # the GIF trailer
        self._file.close()


class NoEncoder(RuntimeError):
    """No ffmpeg for an MP4: the message is one line."""


def ffmpeg_writer(fps: int):
    """matplotlib's FFMpegWriter on imageio-ffmpeg's bundled ffmpeg (a dependency), or on the
    system's; one line (NoEncoder) where neither exists."""
    import shutil

    import matplotlib
    from matplotlib.animation import FFMpegWriter

    try:
        import imageio_ffmpeg

        matplotlib.rcParams["animation.ffmpeg_path"] = imageio_ffmpeg.get_ffmpeg_exe()
    except (ImportError, RuntimeError):
        if shutil.which(matplotlib.rcParams["animation.ffmpeg_path"]) is None:
            raise NoEncoder("an .mp4 needs ffmpeg: pip install imageio-ffmpeg (or install ffmpeg), or save a .gif") from None
    return FFMpegWriter(fps=fps)


class SaveProgress:
    """Progress of an animation being saved (matplotlib's `progress_callback`): a bar on a
    terminal, else a line every 10% of the frames, then one when the file is complete."""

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
