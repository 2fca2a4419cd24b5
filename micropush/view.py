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

from micropush.sim.channel import Channel

TRAIL_S = 3.0  # s of trail behind each body


class TraceSource:
    """Per-step arrays of a recorded episode (trace.parquet of a run directory)."""

    live = False

    def __init__(self, run_dir: Path, seed: int | None):
        import pandas as pd
        from omegaconf import OmegaConf

        path = Path(run_dir) / "trace.parquet"
        if not path.exists():
            raise SystemExit(f"micropush.view: error: {path} does not exist (a run with eval.trace=true writes it)")
        tr = pd.read_parquet(path)
        seeds = sorted(tr.seed.unique())
        seed = seeds[0] if seed is None else seed
        if seed not in seeds:
            raise SystemExit(f"micropush.view: error: --seed {seed} is not in {path} (seeds: {', '.join(map(str, seeds))})")
        self.df = tr[tr.seed == seed].reset_index(drop=True)
        cfg_path = Path(run_dir) / ".hydra" / "config.yaml"
        self.cfg = OmegaConf.load(cfg_path) if cfg_path.exists() else None
        self.title = f"{Path(run_dir).name}, seed {seed}"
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
            raise SystemExit(f"micropush.view: error: {e}") from None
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


def _value(cfg, key: str, default: float) -> float:
    from omegaconf import OmegaConf

    v = OmegaConf.select(cfg, key) if cfg is not None else None
    return float(v) if v is not None else default


class Viewer:
    def __init__(self, source, interactive: bool):
        import matplotlib.pyplot as plt
        from matplotlib.widgets import Button, Slider

        self.src, self.k, self.playing, self.speed = source, 0, interactive, 1.0
        cfg = source.cfg
        self.a_r, self.a_c = _value(cfg, "simulator.robot_radius", 7.0), _value(cfg, "simulator.cell_radius", 10.0)
        self.r_wp, self.e_max = _value(cfg, "task.reach_radius", 2.0), _value(cfg, "task.max_cte", 10.0)
        half = _value(cfg, "simulator.half_extent", 200.0)
        self.width, self.y0 = _value(cfg, "flow.half_width", 200.0), _value(cfg, "flow.centreline_y", 0.0)
        axis = np.radians(_value(cfg, "flow.axis_deg", 0.0))
        self.d = np.array((np.cos(axis), np.sin(axis)))
        self.u_scale = max(_value(cfg, "flow.u_max", 10.8), abs(_value(cfg, "flow.speed", 5.0)), 1.0) * _value(cfg, "flow.scale", 1.0)

        self.fig = plt.figure(figsize=(7.5, 9.0))
        self.ax = self.fig.add_axes((0.08, 0.36, 0.66, 0.6))  # the legend to its right, off the scene
        self.ax_cte = self.fig.add_axes((0.08, 0.22, 0.84, 0.1))
        self.ax_flow = self.fig.add_axes((0.08, 0.1, 0.84, 0.1), sharex=self.ax_cte)
        ax = self.ax
        ref = self.reference()
        # framed on the curve (with room for the bodies and the failure band), not the whole workspace
        margin = 2 * (self.a_r + self.a_c) + self.e_max
        lo = np.maximum(ref.min(axis=0) - margin, -half)
        hi = np.minimum(ref.max(axis=0) + margin, half)
        centre, span = (lo + hi) / 2, float((hi - lo).max()) / 2
        ax.set_xlim(centre[0] - span, centre[0] + span)
        ax.set_ylim(centre[1] - span, centre[1] + span)
        ax.set_aspect("equal")
        ax.tick_params(labelsize=7)
        ax.set_xlabel("x (px)", fontsize=7)
        ax.set_ylabel("y (px)", fontsize=7)
        gx, gy = np.meshgrid(np.linspace(centre[0] - 0.9 * span, centre[0] + 0.9 * span, 9),
                             np.linspace(centre[1] - 0.9 * span, centre[1] + 0.9 * span, 9))
        channel = Channel(self.width, self.y0, np.degrees(axis))
        self.profile = np.vectorize(channel.profile)(gx, gy)
        self.gx, self.gy = gx, gy
        self.quiver = ax.quiver(gx, gy, np.zeros_like(gx), np.zeros_like(gy), color="0.75", scale=8 * self.u_scale,
                                width=0.004, zorder=0)
        ax.plot(ref[:, 0], ref[:, 1], "--", color="orange", lw=1, label="reference")
        self.trail_c, = ax.plot([], [], color="green", lw=0.8, alpha=0.6, label=f"cell trail ({TRAIL_S:g} s)")
        self.trail_r, = ax.plot([], [], color="blue", lw=0.8, alpha=0.6, label=f"robot trail ({TRAIL_S:g} s)")
        self.cell = plt.Circle((0, 0), self.a_c, facecolor="green", alpha=0.5, edgecolor="green", lw=2,
                               label="cell (red rim: contact)")
        self.robot = plt.Circle((0, 0), self.a_r, facecolor="blue", alpha=0.5, label="robot")
        self.reach = plt.Circle((0, 0), self.r_wp, fill=False, color="red", lw=1.5, zorder=5,
                                label=f"reach ({self.r_wp:g} px)")
        for patch in (self.cell, self.robot, self.reach):
            ax.add_patch(patch)
        self.goal, = ax.plot([], [], "r+", ms=8, label="active waypoint")
        self.cmd = ax.quiver([0], [0], [0], [0], color="black", angles="xy", scale_units="xy", scale=1, width=0.005,
                             label="command (0.5 s)")
        self.res = ax.quiver([0], [0], [0], [0], color="magenta", angles="xy", scale_units="xy", scale=1, width=0.005,
                             label="residual (0.5 s)")
        # the status on a white box, above the flow arrows
        self.text = ax.text(0.01, 0.99, "", transform=ax.transAxes, va="top", fontsize=8, family="monospace", zorder=10,
                            bbox={"facecolor": "white", "alpha": 0.95, "edgecolor": "none", "pad": 2})
        ax.legend(fontsize=6, loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0.0)
        ax.set_title(source.title, fontsize=9)
        self.line_cte, = self.ax_cte.plot([], [], lw=0.8)
        self.ax_cte.axhline(self.e_max, color="r", ls=":", lw=0.8, label=f"failure ({self.e_max:g} px)")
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
        return _value(self.src.cfg, "simulator.dt", 1.0 / 60.0)

    def duration(self) -> float:
        return (_value(self.src.cfg, "task.max_steps", 3000) if self.src.live else len(self.src)) * self.dt()

    def reference(self) -> np.ndarray:
        from hydra.utils import instantiate

        if self.src.cfg is not None and "curve" in self.src.cfg:
            try:
                w = np.asarray(instantiate(self.src.cfg.curve))
                return np.vstack([w, w[:1]])
            except Exception:  # noqa: BLE001 - an old run's config: fall back to the waypoints it visited
                pass
        c = self.src.cols
        _, first = np.unique(c["waypoint"], return_index=True)
        pts = np.stack([c["goal_x"][first], c["goal_y"][first]], axis=1)
        return np.vstack([pts, pts[:1]])

    def seek(self, k: int, pause: bool = False) -> None:
        self.k = self.src.ensure(max(0, k))
        if pause:
            self.playing = False
        self.draw()

    def dynamic(self) -> list:
        """The artists that change every frame (blitted while playing)."""
        return [self.trail_c, self.trail_r, self.cell, self.robot, self.reach, self.goal, self.cmd, self.res,
                self.quiver, self.text, *self.cursor]

    def draw_series(self) -> None:
        """The |CTE| and flow lines: the whole episode for a recording, the steps so far live."""
        c = self.src.cols
        self.line_cte.set_data(c["t"], np.abs(c["cte"]))
        self.line_flow.set_data(c["t"], c["flow_speed"])
        span = max(self.duration(), float(c["t"][-1]) if len(c["t"]) else 1.0)
        self.ax_cte.set_xlim(0, span)
        self.ax_cte.set_ylim(0, max(self.e_max * 1.1, float(np.abs(c["cte"]).max()) * 1.1))
        fmax = max(1.0, float(np.abs(c["flow_speed"]).max()) * 1.1, self.u_scale)
        self.ax_flow.set_ylim(-fmax, fmax)
        self._series_len = len(c["t"])

    def draw(self) -> None:
        c, k = self.src.cols, self.k
        lo = max(0, k - int(TRAIL_S / self.dt()))
        self.trail_c.set_data(c["cell_x"][lo:k + 1], c["cell_y"][lo:k + 1])
        self.trail_r.set_data(c["robot_x"][lo:k + 1], c["robot_y"][lo:k + 1])
        self.cell.center = (c["cell_x"][k], c["cell_y"][k])
        self.cell.set_edgecolor("red" if c["contact"][k] else "green")
        self.robot.center = (c["robot_x"][k], c["robot_y"][k])
        self.reach.center = (c["goal_x"][k], c["goal_y"][k])
        self.goal.set_data([c["goal_x"][k]], [c["goal_y"][k]])
        u = np.array((c["u_x"][k], c["u_y"][k]))
        du = u - np.array((c["u_nom_x"][k], c["u_nom_y"][k]))
        for arrow, v in ((self.cmd, u), (self.res, du)):
            arrow.set_offsets([[c["robot_x"][k], c["robot_y"][k]]])
            arrow.set_UVC([0.5 * v[0]], [0.5 * v[1]])
        speed = c["flow_speed"][k]
        self.quiver.set_UVC(speed * self.profile * self.d[0], speed * self.profile * self.d[1])
        self.text.set_text(f"t = {c['t'][k]:6.2f} s  step {int(c['step'][k]):4d}  waypoint {int(c['waypoint'][k]):3d}\n"
                           f"phase {c['phase'][k]:8s} flow {speed:+6.2f} px/s  |CTE| {abs(c['cte'][k]):5.2f} px")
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


def benchmark(viewer: Viewer, source) -> None:
    """Print the frame rate of playing: the static figure once, then per frame only the moving
    artists (blitting), on every control step of the episode; and a full redraw's for comparison."""
    n = source.ensure(10**9) + 1
    viewer.draw()
    canvas = viewer.fig.canvas
    for a in viewer.dynamic():
        a.set_animated(True)
    canvas.draw()
    background = canvas.copy_from_bbox(viewer.fig.bbox)
    t0 = time.perf_counter()
    for k in range(n):
        viewer.k = k
        viewer.draw()
        canvas.restore_region(background)
        for a in viewer.dynamic():
            a.axes.draw_artist(a)
        canvas.blit(viewer.fig.bbox)
    dt = time.perf_counter() - t0
    print(f"played {n} frames (every control step of a {n}-step episode) in {dt:.1f} s: {n / dt:.1f} frames/s "
          f"(a full redraw per frame: {1.0 / _full_redraw_s(viewer):.1f} frames/s)")


def save(viewer: Viewer, source, path: Path, at: float | None, every: int) -> None:
    """A still (.png, at time `at` s or the end) or the whole episode (.gif, .mp4; a frame every `every` steps)."""
    if path.suffix.lower() == ".png":
        end = source.ensure(10**9)
        viewer.seek(end if at is None else int(round(at / viewer.dt())))
        viewer.fig.savefig(path, dpi=100)
        return
    from matplotlib.animation import FuncAnimation

    from micropush.animation import GifStream, SaveProgress, ffmpeg_writer

    frames = list(range(0, source.ensure(10**9) + 1, every))

    def frame(k):
        viewer.k = k
        viewer.draw()
        return []

    # a GIF is written frame by frame (memory flat in the episode's length); an MP4 through ffmpeg
    writer = GifStream(fps=15) if path.suffix.lower() == ".gif" else ffmpeg_writer(15)
    anim = FuncAnimation(viewer.fig, frame, frames=frames, blit=False)
    with SaveProgress(path, len(frames)) as progress:
        anim.save(path, writer=writer, dpi=80, progress_callback=progress)


def _full_redraw_s(viewer, n: int = 10) -> float:
    for a in viewer.dynamic():
        a.set_animated(False)
    t0 = time.perf_counter()
    for _ in range(n):
        viewer.fig.canvas.draw()
    return (time.perf_counter() - t0) / n


class OneLineParser(argparse.ArgumentParser):
    """Bad arguments get one line (argparse adds a usage line; --help still shows it)."""

    def error(self, message: str):
        self.exit(2, f"{self.prog}: error: {message}\n")


def main(argv: list[str] | None = None) -> None:
    argv = sys.argv[1:] if argv is None else argv
    p = OneLineParser(prog="python -m micropush.view", description=__doc__,
                      formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("target", nargs="*", help="a run directory (holds trace.parquet), or Hydra overrides key=value")
    p.add_argument("--seed", type=int, default=None, help="the episode seed (default: the run's first; live: 0)")
    p.add_argument("--save", type=Path, default=None, help="PATH.png (a still at --time) or PATH.gif / PATH.mp4")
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
        source = TraceSource(Path(args.target[0]), args.seed)
    import matplotlib

    headless = args.save is not None or args.benchmark
    if headless:
        matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    viewer = Viewer(source, interactive=not headless)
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
