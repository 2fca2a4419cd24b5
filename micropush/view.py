"""Watch an episode: `python -m micropush.view RUN_DIR [--seed N]` plays one from a run's
trace.parquet; `python -m micropush.view controller=mpc curve=square ...` (Hydra overrides) runs
one episode live in the same window, stepping the simulation as it plays.

The window: the workspace with the channel flow (arrows scaled by the current centreline
speed), the reference curve, the active waypoint and its reach circle, robot and cell with
trails, contact (the cell's outline turns red), the applied command and the residual as arrows;
under it |CTE| and the centreline flow speed over time with a cursor; Play/Pause, Step, a speed
slider and a time slider. `--save PATH.png [--time T]` renders a still and `--save PATH.gif|.mp4`
the whole episode without a display. It reads traces (or steps an `Episode`) and never sits on
the simulator's hot path.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np


class TraceSource:
    """Per-step arrays of a recorded episode (trace.parquet of a run directory or of a published
    study, which holds several controllers and curves: `pick` chooses, e.g. {"controller": "mpc"}).

    The run's sizes come from its `.hydra/config.yaml`, or else from the episode's row of the
    `episodes.csv` beside the trace (a study's tidy results carry the config as dotted columns).
    """

    live = False

    def __init__(self, run_dir: Path, seed: int | None, pick: dict[str, str] | None = None):
        import pandas as pd
        from omegaconf import OmegaConf

        run_dir = Path(run_dir)
        path = run_dir / "trace.parquet"
        if not path.exists():
            fail(f"{path} does not exist (a run with eval.trace=true writes it)")
        tr = pd.read_parquet(path)
        for key, value in (pick or {}).items():
            if value not in set(tr[key]):
                fail(f"--{key} {value} is not in {path} "
                                 f"({key}s: {', '.join(sorted(map(str, set(tr[key]))))})")
            tr = tr[tr[key] == value]
        for key in ("controller", "curve"):
            if tr[key].nunique() > 1:
                fail(f"{path} holds several {key}s "
                                 f"({', '.join(sorted(map(str, set(tr[key]))))}): choose one with --{key}")
        seeds = sorted(tr.seed.unique())
        seed = seeds[0] if seed is None else seed
        if seed not in seeds:
            fail(f"--seed {seed} is not in {path} (seeds: {', '.join(map(str, seeds))})")
        self.df = tr[tr.seed == seed].reset_index(drop=True)
        cfg_path, rows = run_dir / ".hydra" / "config.yaml", run_dir / "episodes.csv"
        if cfg_path.exists():
            self.cfg = OmegaConf.load(cfg_path)
        elif rows.exists():
            ep = pd.read_csv(rows)
            first = self.df.iloc[0]
            match = ep[(ep.seed == seed) & (ep.controller == first.controller) & (ep.curve == first.curve)]
            self.cfg = match.iloc[0] if len(match) else None
        else:
            self.cfg = None
        self.title = f"{run_dir.name}, seed {seed}"
        self.cols = {c: self.df[c].to_numpy() for c in self.df.columns}

    def __len__(self) -> int:
        return len(self.df)

    def ensure(self, k: int) -> int:
        return min(k, len(self) - 1)


class LiveSource:
    """One episode of a composed config, stepped on demand (the live mode)."""

    live = True

    def __init__(self, overrides: list[str], seed: int):
        from micropush.build import build_controller, build_task
        from micropush.config import compose_config
        from micropush.rollout import TRACE_COLUMNS, Episode
        from micropush.schema import ConfigError, validate

        self.cfg = compose_config(overrides)
        try:
            validate(self.cfg)
        except ConfigError as e:
            fail(f"{e}")
        self.episode = Episode(build_task(self.cfg), build_controller(self.cfg), seed)
        self.columns = TRACE_COLUMNS
        self.title = f"{' '.join(overrides) or 'defaults'} (seed {seed}, live)"
        self.cols: dict[str, np.ndarray] = {c: np.zeros(0) for c in TRACE_COLUMNS}
        self.ensure(0)

    def __len__(self) -> int:
        return len(self.episode.trace["step"])

    def ensure(self, k: int) -> int:
        """Step the simulation until step k is recorded (or the episode ends); the last index."""
        if len(self) <= k and not self.episode.done:
            while len(self) <= k and not self.episode.done:
                self.episode.step()
            self.cols = {c: np.asarray(v) for c, v in self.episode.trace.items()}
        return min(k, len(self) - 1)


class Viewer:
    """The scene (micropush.episode_figure) above |CTE| and the centreline flow over time, with a cursor;
    Play/Pause, Step and speed and time sliders when interactive."""

    def __init__(self, source, interactive: bool):
        import matplotlib.pyplot as plt
        from matplotlib.widgets import Button, Slider

        from micropush.episode_figure import Geometry, Scene, reference

        self.src, self.k, self.playing, self.speed = source, 0, interactive, 1.0
        self.geo = Geometry.from_config(source.cfg)
        self.fig = plt.figure(figsize=(7.5, 9.0))
        self.ax = self.fig.add_axes((0.08, 0.36, 0.66, 0.6))  # the legend to its right, off the scene
        self.ax_cte = self.fig.add_axes((0.08, 0.22, 0.84, 0.1))
        self.ax_flow = self.fig.add_axes((0.08, 0.1, 0.84, 0.1), sharex=self.ax_cte)
        self.scene = Scene(self.ax, self.geo, reference(source.cols, source.cfg))
        self.ax.set_title(source.title, fontsize=9)
        self.line_cte, = self.ax_cte.plot([], [], lw=0.8)
        self.ax_cte.axhline(self.geo.max_cte, color="r", ls=":", lw=0.8, label=f"failure ({self.geo.max_cte:g} px)")
        self.ax_cte.legend(fontsize=6, loc="upper right")
        self.ax_cte.set_ylabel("|CTE| (px)", fontsize=7)
        self.line_flow, = self.ax_flow.plot([], [], lw=0.8, color="tab:purple")
        self.ax_flow.set_ylabel("flow (px/s)", fontsize=7)
        self.ax_flow.set_xlabel("t (s)", fontsize=7)
        for a in (self.ax_cte, self.ax_flow):
            a.tick_params(labelsize=7)
        self.cursor = [a.axvline(0, color="k", lw=0.8) for a in (self.ax_cte, self.ax_flow)]
        self.widgets = []
        if interactive:
            b_play = Button(self.fig.add_axes((0.08, 0.02, 0.12, 0.04)), "Play/Pause")
            b_step = Button(self.fig.add_axes((0.21, 0.02, 0.08, 0.04)), "Step")
            self.s_speed = Slider(self.fig.add_axes((0.38, 0.045, 0.2, 0.02)), "speed", 0.25, 8.0, valinit=1.0)
            self.s_time = Slider(self.fig.add_axes((0.38, 0.015, 0.54, 0.02)), "t (s)", 0.0, self.duration(), valinit=0.0)
            b_play.on_clicked(lambda _: setattr(self, "playing", not self.playing))
            b_step.on_clicked(lambda _: self.seek(self.k + 1, pause=True))
            self.s_speed.on_changed(lambda v: setattr(self, "speed", v))
            self.s_time.on_changed(lambda v: None if self._moving else self.seek(int(round(v / self.dt())), pause=True))
            self._moving = False
            self.widgets = [b_play, b_step, self.s_speed, self.s_time]

    def dt(self) -> float:
        return self.geo.dt

    def duration(self) -> float:
        return (int(self.src.cfg.task.max_steps) if self.src.live else len(self.src)) * self.dt()

    def seek(self, k: int, pause: bool = False) -> None:
        self.k = self.src.ensure(max(0, k))
        if pause:
            self.playing = False
        self.draw()

    def dynamic(self) -> list:
        """The artists that change every frame (blitted while playing)."""
        return [*self.scene.artists(), *self.cursor]

    def draw_series(self) -> None:
        """The |CTE| and flow lines: the whole episode for a recording, the steps so far live."""
        c = self.src.cols
        self.line_cte.set_data(c["t"], np.abs(c["cte"]))
        self.line_flow.set_data(c["t"], c["flow_speed"])
        span = max(self.duration(), float(c["t"][-1]) if len(c["t"]) else 1.0)
        self.ax_cte.set_xlim(0, span)
        # an invalid episode's last step has no CTE (NaN): the limits from the finite values
        cte = np.abs(np.asarray(c["cte"], float))
        flow = np.abs(np.asarray(c["flow_speed"], float))
        top = float(cte[np.isfinite(cte)].max()) if np.isfinite(cte).any() else 0.0
        self.ax_cte.set_ylim(0, max(self.geo.max_cte * 1.1, top * 1.1))
        fmax = max(1.0, float(flow[np.isfinite(flow)].max()) * 1.1 if np.isfinite(flow).any() else 1.0, self.geo.flow_peak)
        self.ax_flow.set_ylim(-fmax, fmax)
        self._series_len = len(c["t"])

    def draw(self) -> None:
        c, k = self.src.cols, self.k
        self.scene.show(c, k)
        if getattr(self, "_series_len", -1) != len(c["t"]) and (not self.src.live or k % 30 == 0 or self.src.episode.done):
            self.draw_series()
        for line in self.cursor:
            line.set_xdata([c["t"][k]] * 2)
        if self.widgets and (not self.playing or k % 30 < 2):
            self._moving = True  # the slider follows the cursor, a few times a second (it redraws the figure)
            self.s_time.set_val(c["t"][k])
            self._moving = False

    def advance(self, _frame=None):
        if self.playing:
            # one frame every 1/30 s of wall time shows speed / 30 s of episode time
            n = max(1, int(round(self.speed * 2)))
            new = self.src.ensure(self.k + n)
            if new == self.k:
                self.playing = False
            self.k = new
            self.draw()
        return self.dynamic()


def fail(message: str) -> None:
    """The one-line refusal of every micropush command: the prefix, the message, exit 2."""
    print(f"micropush: error: {message}", file=sys.stderr)
    raise SystemExit(2)


def benchmark(viewer: Viewer, source) -> None:
    """Print the frame rate of playing: the static figure once, then per frame only the moving
    artists (blitting), on every control step of the episode; and a full redraw's for comparison."""
    n = source.ensure(10**9) + 1
    from micropush.animation import Blit

    viewer.draw()
    blit = Blit(viewer.fig, viewer.dynamic())
    t0 = time.perf_counter()
    for k in range(n):
        viewer.k = k
        viewer.draw()
        blit.draw()
        viewer.fig.canvas.blit(viewer.fig.bbox)
    dt = time.perf_counter() - t0
    blit.close()
    print(f"played {n} frames (every control step of a {n}-step episode) in {dt:.1f} s: {n / dt:.1f} frames/s "
          f"(a full redraw per frame: {1.0 / _full_redraw_s(viewer):.1f} frames/s)")


def save(viewer: Viewer, source, path: Path, at: float | None, every: int) -> None:
    """A still (.png, at time `at` s or the end) or the whole episode (.gif, .mp4; a frame every `every` steps)."""
    end = source.ensure(10**9)
    if path.suffix.lower() == ".png":
        viewer.seek(end if at is None else int(round(at / viewer.dt())))
        viewer.fig.savefig(path, dpi=100)
        return
    from micropush.animation import save_frames

    viewer.seek(0)  # the |CTE| and flow series are whole: drawn once, under the moving artists

    def show(k: int) -> None:
        viewer.k = k
        viewer.draw()

    save_frames(viewer.fig, viewer.dynamic(), show, range(0, end + 1, every), path, fps=15, dpi=80)


def _full_redraw_s(viewer, n: int = 10) -> float:
    t0 = time.perf_counter()
    for _ in range(n):
        viewer.fig.canvas.draw()
    return (time.perf_counter() - t0) / n


class OneLineParser(argparse.ArgumentParser):
    """Bad arguments get one line (argparse adds a usage line; --help still shows it)."""

    def error(self, message: str):
        self.exit(2, f"micropush: error: {message}\n")


def main(argv: list[str] | None = None) -> None:
    argv = sys.argv[1:] if argv is None else argv
    p = OneLineParser(prog="python -m micropush.view", description=__doc__,
                      formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("target", nargs="*", help="a run directory (holds trace.parquet), or Hydra overrides key=value")
    p.add_argument("--seed", type=int, default=None, help="the episode seed (default: the run's first; live: 0)")
    p.add_argument("--save", type=Path, default=None, help="PATH.png (a still at --time) or PATH.gif / PATH.mp4")
    p.add_argument("--controller", default=None, help="the controller, where the trace holds several (a study's)")
    p.add_argument("--curve", default=None, help="the curve, where the trace holds several (a study's)")
    p.add_argument("--time", type=float, default=None, help="the still's time (s; default: the end)")
    p.add_argument("--every", type=int, default=4, help="control steps per frame of a saved animation")
    p.add_argument("--benchmark", action="store_true", help="time drawing every frame of the episode, print frames/s")
    args = p.parse_args(argv)
    if args.save is not None and args.save.suffix.lower() not in (".png", ".gif", ".mp4"):
        p.error(f"--save {args.save}: the suffix must be .png, .gif or .mp4")
    if args.save is not None and not args.save.parent.is_dir():
        p.error(f"--save {args.save}: no such folder {args.save.parent} (create it first)")
    if args.every < 1:
        p.error(f"--every {args.every}: must be >= 1 (control steps per frame)")
    if args.time is not None and not args.time >= 0:
        p.error(f"--time {args.time}: must be >= 0 (s)")
    overrides = [a for a in args.target if "=" in a]
    if overrides or not args.target:
        source = LiveSource(overrides, args.seed if args.seed is not None else 0)
    else:
        if len(args.target) != 1:
            p.error(f"one run directory, not {args.target}")
        pick = {k: v for k, v in (("controller", args.controller), ("curve", args.curve)) if v is not None}
        source = TraceSource(Path(args.target[0]), args.seed, pick)
    import matplotlib

    headless = args.save is not None or args.benchmark
    if headless:
        matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from micropush.episode_figure import SceneError

    try:
        viewer = Viewer(source, interactive=not headless)
    except SceneError as e:
        fail(f"{e}")
    if args.benchmark:
        benchmark(viewer, source)
        return
    if args.save is not None:
        from micropush.animation import NoEncoder

        try:
            save(viewer, source, args.save, args.time, args.every)
        except NoEncoder as e:
            p.error(f"--save {args.save}: {e}")
        print(f"wrote {args.save}")
        return
    from matplotlib.animation import FuncAnimation

    viewer.draw()
    viewer.anim = FuncAnimation(viewer.fig, viewer.advance, interval=33, blit=True, cache_frame_data=False)
    plt.show()


if __name__ == "__main__":
    main()
