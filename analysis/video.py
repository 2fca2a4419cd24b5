"""Render one episode of a run's trace.parquet as a GIF (Pillow) or MP4 (imageio-ffmpeg, if installed).

    python -m analysis.video runs/<run dir> --seed 0 --controller mpc --out episode.gif

Shows the reference, the cell and robot with their trails, the active waypoint with its reach
region, the contact flag and the flow speed; one frame every `--every` control steps.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import pandas as pd  # noqa: E402
from matplotlib.animation import FuncAnimation  # noqa: E402

from analysis.figures import reference  # noqa: E402
from micropush.animation import GifStream, SaveProgress, ffmpeg_writer  # noqa: E402


def render(trace: pd.DataFrame, out: Path, every: int = 4, fps: int = 15, a_r: float = 7.0, a_c: float = 10.0,
           r_wp: float = 2.0) -> Path:
    ref = reference(trace)
    frames = trace.iloc[::every]
    fig, ax = plt.subplots(figsize=(5, 5))
    ax.plot(ref[:, 0], ref[:, 1], color="orange", ls="--", lw=1)
    pad = 25
    ax.set_xlim(ref[:, 0].min() - pad, ref[:, 0].max() + pad)
    ax.set_ylim(ref[:, 1].min() - pad, ref[:, 1].max() + pad)
    ax.set_aspect("equal")
    cell_trail, = ax.plot([], [], color="green", lw=0.8)
    robot_trail, = ax.plot([], [], color="blue", lw=0.8, alpha=0.6)
    cell = plt.Circle((0, 0), a_c, color="green", alpha=0.5)
    robot = plt.Circle((0, 0), a_r, color="blue", alpha=0.5)
    reach = plt.Circle((0, 0), r_wp, fill=False, color="red")
    for patch in (cell, robot, reach):
        ax.add_patch(patch)
    text = ax.text(0.02, 0.98, "", transform=ax.transAxes, va="top", fontsize=8, family="monospace")

    def draw(i):
        row = frames.iloc[i]
        past = trace[trace.step <= row.step]
        cell_trail.set_data(past.cell_x, past.cell_y)
        robot_trail.set_data(past.robot_x, past.robot_y)
        cell.center = (row.cell_x, row.cell_y)
        robot.center = (row.robot_x, row.robot_y)
        reach.center = (row.goal_x, row.goal_y)
        text.set_text(f"t = {row.t:5.1f} s   contact {'on ' if row.contact else 'off'}\n"
                      f"flow {row.flow_speed:+5.1f} px/s   |CTE| {abs(row.cte):4.1f} px   {row.phase}")
        return cell_trail, robot_trail, cell, robot, reach, text

    anim = FuncAnimation(fig, draw, frames=len(frames), blit=True)
    out.parent.mkdir(parents=True, exist_ok=True)
    writer = GifStream(fps=fps) if out.suffix == ".gif" else ffmpeg_writer(fps)
    with SaveProgress(out, len(frames)) as progress:
        anim.save(out, writer=writer, progress_callback=progress)
    plt.close(fig)
    return out


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("run", help="a run directory holding trace.parquet")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--controller", default=None, help="pick one controller if the trace holds several")
    p.add_argument("--every", type=int, default=4, help="control steps per frame")
    p.add_argument("--out", default="episode.gif", help=".gif (Pillow) or .mp4 (imageio-ffmpeg)")
    args = p.parse_args()
    tr = pd.read_parquet(Path(args.run) / "trace.parquet")
    tr = tr[tr.seed == args.seed]
    if args.controller:
        tr = tr[tr.controller == args.controller]
    if tr.empty:
        raise SystemExit(f"--seed={args.seed} is not allowed: no such episode in {args.run}/trace.parquet")
    print(f"wrote {render(tr, Path(args.out), every=args.every)}")


if __name__ == "__main__":
    main()
