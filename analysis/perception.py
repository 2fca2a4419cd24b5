"""What a camera costs each controller, and how well the tracker sees: the perception studies.

    python -m analysis perception run          (experiment=perception: 5 controllers x 9 views x 2 flows x 20 seeds)
    python -m analysis perception_optics run   (experiment=perception_optics: the PID under 9 optics x 5 seeds)
    python -m analysis perception tables|figures

perception: per controller (conf/contender), flow scale and view (state sensing, or a camera at 60
or 24 fps with 0-3 frames of latency), the success rate and the whole-episode mean |CTE| (px), each
with its 95% bootstrap interval, and their paired differences from the same controller with state
sensing on the same seeds. perception_optics: per optics cell, each object's tracking error (seen
against true at the same instant, px: the episode's median, p95 and max, averaged over episodes)
and miss rate, with intervals over episodes.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from analysis.collect import collect
from analysis.render import band, bars, ci_cells, facets, save, write
from analysis.stats import bootstrap_ci, keyed_rng
from analysis.study import Publish, Study

CONTROLLERS = {  # conf/contender option -> its label
    "pid": "PID",
    "mpc": "MPC",
    "mpc_stress": "MPC, stress-tuned",
    "resrl_nominal": "ResRL-MPC (shipped, a=0.15)",
    "stress_a030_s0": "ResRL-MPC, stress-trained (a=0.30)",
}
STATE = "view_state"


def views(episodes: pd.DataFrame) -> pd.DataFrame:
    """The episodes with `fps` (the control rate 1/simulator.dt for state sensing, the camera's
    frame rate otherwise) and `latency` (frames)."""
    cam = episodes.perception != STATE
    fps = np.where(cam, episodes.get("sensing.frame_rate", np.nan), 1.0 / episodes["simulator.dt"].astype(float))
    lat = np.where(cam, episodes.get("sensing.latency", np.nan), 0.0)
    return episodes.assign(fps=fps.astype(float), latency=lat.astype(float), camera=cam)


def summary(episodes: pd.DataFrame, seed: int = 0) -> pd.DataFrame:
    """One row per (controller, flow scale, view): success and mean |CTE| with intervals, and the
    paired differences from state sensing."""
    rows = []
    ep = views(episodes)
    for (contender, scale), group in ep.groupby(["contender", "flow.scale"], sort=False):
        base = group[group.perception == STATE].set_index("seed")
        for view, cell in group.groupby("perception", sort=True):
            c = cell.set_index("seed")
            row = {"controller": contender, "flow_scale": float(scale), "view": view,
                   "fps": float(c.fps.iloc[0]), "latency": float(c.latency.iloc[0]), "n": len(c)}
            for col, name in (("success", "success"), ("cte_mean", "cte")):
                m, lo, hi = bootstrap_ci(c[col].to_numpy(float), keyed_rng("perception", contender, scale, view, col, seed=seed))
                row |= {name: m, f"{name}_lo": lo, f"{name}_hi": hi}
                both = c.index.intersection(base.index)
                if view != STATE and len(both):
                    d = (c.loc[both, col] - base.loc[both, col]).to_numpy(float)
                    m, lo, hi = bootstrap_ci(d, keyed_rng("perception-paired", contender, scale, view, col, seed=seed))
                else:
                    m = lo = hi = np.nan
                row |= {f"d_{name}": m, f"d_{name}_lo": lo, f"d_{name}_hi": hi}
            rows.append(row)
    t = pd.DataFrame(rows)
    t["order"] = t.controller.map({k: i for i, k in enumerate(CONTROLLERS)})
    t["camera"] = t.view != STATE  # state sensing first, then the camera from 60 fps down
    return t.sort_values(["order", "flow_scale", "camera", "fps", "latency"], ascending=[True, True, True, False, True],
                         kind="stable").drop(columns=["order", "camera"]).reset_index(drop=True)


def optics_summary(episodes: pd.DataFrame, seed: int = 0) -> pd.DataFrame:
    rows = []
    for cell, group in episodes.groupby("perception", sort=True):
        row = {"optics": cell, "n": len(group)}
        for col in ("success", "track_robot_median", "track_robot_p95", "track_robot_max", "miss_robot",
                    "track_cell_median", "track_cell_p95", "track_cell_max", "miss_cell"):
            m, lo, hi = bootstrap_ci(group[col].to_numpy(float), keyed_rng("optics", cell, col, seed=seed))
            row |= {col: m, f"{col}_lo": lo, f"{col}_hi": hi}
        rows.append(row)
    t = pd.DataFrame(rows)  # the defaults first, then each optic varied
    return t.sort_values("optics", key=lambda c: c != "optics_default", kind="stable").reset_index(drop=True)


def _label(view: str) -> str:
    if view == STATE:
        return "state (60 Hz)"
    fps, lat = view.removeprefix("view_camera_").split("_")
    return f"camera {fps.removesuffix('fps')} fps, {lat.removeprefix('lat')} frame(s) late"


def draw(roots: list[Path], tables: Path | None, figures: Path | None) -> None:
    episodes = collect(*roots)
    t = summary(episodes)
    if tables is not None:
        out = pd.DataFrame({
            "controller": t.controller.map(CONTROLLERS),
            "flow scale": t.flow_scale.map(lambda v: f"{v:g}"),
            "view": t.view.map(_label),
            "n": t.n,
            "success [95% CI]": ci_cells(t, "success"),
            "success - state [95% CI]": ci_cells(t, "d_success", sign=True),
            "mean abs CTE, px [95% CI]": ci_cells(t, "cte"),
            "CTE - state, px [95% CI]": ci_cells(t, "d_cte", sign=True),
        })
        write(out, tables / "perception", "Each controller on clover, 20 test seeds per cell, with state sensing and "
              "with a camera in the loop (sensing=camera: rendered brightfield frames, the OpenCV tracker, a Kalman "
              "filter per object); differences are paired on the seeds against the same controller with state sensing. "
              "CTE: the whole-episode mean |cross-track error|.")
    if figures is not None:
        import seaborn as sns

        sns.set_theme(style="whitegrid", context="paper")  # the studies' one style, whatever ran before
        fig, axes = facets(2, 2, (4.2, 3.0), sharey="row")
        palette = sns.color_palette(n_colors=len(CONTROLLERS))
        for i, scale in enumerate(sorted(t.flow_scale.unique())):
            for j, fps in enumerate((60.0, 24.0)):
                ax = axes[i][j]
                for k, (name, label) in enumerate(CONTROLLERS.items()):
                    cell = t[(t.controller == name) & (t.flow_scale == scale) & (t.view != STATE) & (t.fps == fps)]
                    if cell.empty:
                        continue
                    band(ax, cell.latency, cell.success, cell.success_lo, cell.success_hi, palette[k], label=label)
                    state = t[(t.controller == name) & (t.flow_scale == scale) & (t.view == STATE)]
                    if len(state):
                        ax.axhline(float(state.success.iloc[0]), color=palette[k], ls=":", lw=1)
                ax.set_title(f"flow x{scale:g}, camera {fps:g} fps", fontsize=9)
                ax.set_xticks([0, 1, 2, 3])
                ax.set_ylim(-0.05, 1.05)
                if i == 1:
                    ax.set_xlabel("camera latency (frames)")
                if j == 0:
                    ax.set_ylabel("success rate")
        axes[0][0].legend(fontsize=7, loc="lower left")
        fig.suptitle("Success with a camera in the loop (dotted: the same controller with state sensing)", fontsize=10)
        save(fig, figures, "perception")


def draw_optics(roots: list[Path], tables: Path | None, figures: Path | None) -> None:
    episodes = collect(*roots)
    t = optics_summary(episodes)
    if tables is not None:
        out = pd.DataFrame({"optics": t.optics.str.removeprefix("optics_"), "n": t.n})
        for obj in ("robot", "cell"):
            out[f"{obj} median, px"] = ci_cells(t, f"track_{obj}_median", 3)
            out[f"{obj} p95, px"] = ci_cells(t, f"track_{obj}_p95", 3)
            out[f"{obj} max, px"] = ci_cells(t, f"track_{obj}_max", 2)
            out[f"{obj} missed"] = ci_cells(t, f"miss_{obj}", 4)
        out["success"] = ci_cells(t, "success")
        write(out, tables / "perception_optics", "The PID on clover under the paper's flow with a camera at 60 fps, one "
              "optic varied at a time (conf/perception/optics_*), 5 test seeds each: per episode the median, p95 and max "
              "of each object's tracking error (the controller's view against the truth at the same instant, px) and "
              "the share of frames it was missed in, averaged over the episodes [95% CI].")
    if figures is not None:
        import seaborn as sns

        sns.set_theme(style="whitegrid", context="paper")
        # only the columns drawn: the episode rows carry every config column
        long = pd.concat([pd.DataFrame({"optics": episodes.perception.str.removeprefix("optics_"), "object": obj,
                                        "error": episodes[f"track_{obj}_median"]}) for obj in ("robot", "cell")])
        fig, axes = facets(1, 1, (9.0, 3.2))
        order = [o.removeprefix("optics_") for o in t.optics]
        bars(axes[0][0], long, "optics", "error", order, hue="object", hue_order=["robot", "cell"], key="optics")
        axes[0][0].set_ylabel("median tracking error (px)")
        axes[0][0].tick_params(axis="x", labelrotation=30, labelsize=7)
        axes[0][0].legend(fontsize=8)
        save(fig, figures, "perception_optics")


STUDIES = (
    Study("perception", "5 controllers with state sensing and a camera (60, 24 fps; 0-3 frames late) x 2 flows x 20 seeds",
          tables=lambda results, out: draw([results / "perception"], out, None),
          figures=lambda results, out: draw([results / "perception"], None, out),
          sweep="runs/perception", publish=Publish(format="parquet"), blas_pin=True),
    Study("perception_optics", "the tracker's error and misses under 9 optics (blur, noise, contrast), the PID x 5 seeds",
          tables=lambda results, out: draw_optics([results / "perception_optics"], out, None),
          figures=lambda results, out: draw_optics([results / "perception_optics"], None, out),
          sweep="runs/perception_optics"),
)
