"""The main comparison (Sec. VI-A): PID, MPC, the flow-aware MPC and ResRL-MPC on circle, clover
and square under the paper's flow, 20 seeds each (experiment=main_table).

Its table, the per-curve comparison with 95% bootstrap intervals over seeds and, for success and
CTE, the probability that a method beats each other controller on paired seeds (missing or failed
cells of the grid reported as such): tables/comparison.{md,tex}. Its figures: quantitative
(success, completion time, CTE, progress with the tables' intervals), rollouts (reference and
executed cell paths, tracking error, flow and cell speed; one seed), snapshot (one instant, drawn
by the viewer's scene) and poiseuille (the flow profile at the bounds of the centreline speed).

    python -m analysis.main_table RUNS... [--tables DIR] [--figures DIR] [--method resrl]
                                  [--controllers pid,mpc,...] [--curves circle,clover,square]
"""

from __future__ import annotations

import argparse
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402
import seaborn as sns  # noqa: E402

from analysis.collect import collect, failed_jobs, swept  # noqa: E402
from analysis.render import WRITTEN, bars, comparison_cells, comparison_legend, facets, save, write  # noqa: E402
from analysis.stats import comparison  # noqa: E402
from analysis.study import Publish, Study  # noqa: E402
from micropush.episode_figure import Geometry, Scene, reference  # noqa: E402  (the viewer's scene)
from micropush.sim.channel import poiseuille_profile  # noqa: E402  (the one formula; no simulator)

ORDER = swept("main_table", "controller")
CURVES = swept("main_table", "curve")


def traces(roots) -> pd.DataFrame:
    frames = [pd.read_parquet(f) for root in roots for f in sorted(Path(root).rglob("trace.parquet"))]
    return pd.concat(frames, ignore_index=True) if frames else pd.DataFrame()


def quantitative(ep: pd.DataFrame, out: Path) -> None:
    order = [c for c in ORDER if c in set(ep.controller)]
    panels = [("success", "success rate", ep), ("completion_time_s", "completion time (s)", ep[ep.success == 1]),
              ("cte_mean", "CTE (px)", ep[ep.success == 1]), ("progress", "progress ratio", ep)]
    curves = [c for c in CURVES if c in set(ep.curve)]
    fig, axes = facets(len(curves), 4, (3.5, 3))
    for i, curve in enumerate(curves):
        for j, (col, label, data) in enumerate(panels):
            ax = axes[i, j]
            bars(ax, data[data.curve == curve], "controller", col, order, key=f"quantitative {curve}")
            ax.set_title(f"{curve}: {label}", fontsize=9)
            ax.set_xlabel("")
            ax.set_ylabel("")
    fig.tight_layout()
    save(fig, out, "quantitative")


def rollouts(tr: pd.DataFrame, e_max: float, out: Path, seed: int = 0) -> None:
    """`e_max`: the failure threshold of |CTE| (px), the runs' task.max_cte."""
    tr = tr[tr.seed == seed]
    curves = [c for c in CURVES if c in set(tr.curve)]
    if not curves:
        return
    fig, axes = facets(4, len(curves), (4.5, 3))
    for j, curve in enumerate(curves):
        sub = tr[tr.curve == curve]
        ref = reference(sub)
        ax = axes[0, j]
        ax.plot(ref[:, 0], ref[:, 1], "k--", lw=1, label="reference")
        for ctl, g in sub.groupby("controller"):
            ax.plot(g.cell_x, g.cell_y, lw=1, label=ctl)
            axes[1, j].plot(g.t, g.cte.abs(), lw=0.8, label=ctl)
            axes[2, j].plot(g.t, g.flow_speed, lw=0.8, label=ctl)
            speed = np.hypot(np.diff(g.cell_x), np.diff(g.cell_y)) / np.diff(g.t)
            axes[3, j].plot(g.t.to_numpy()[1:], pd.Series(speed).rolling(15, min_periods=1).mean(), lw=0.8)
        ax.set_aspect("equal")
        ax.set_title(f"{curve} (seed {seed})")
        ax.legend(fontsize=7)
        axes[1, j].axhline(e_max, color="r", ls=":", lw=1, label="failure threshold")
        axes[1, j].set_ylabel("|CTE| (px)")
        axes[2, j].set_ylabel("centreline flow (px/s)")
        axes[3, j].set_ylabel("cell speed (px/s)")
        axes[3, j].set_xlabel("t (s)")
    fig.tight_layout()
    save(fig, out, "rollouts")


def snapshot(tr: pd.DataFrame, ep: pd.DataFrame, out: Path, curve: str = "clover", step: int = 600) -> None:
    """One instant of the first traced episode on `curve`, drawn by the viewer's scene
    (micropush.episode_figure) to the sizes in the episode's result row."""
    if curve not in set(tr.curve):
        curve = tr.curve.iloc[0]
    sub = tr[(tr.curve == curve) & (tr.seed == tr.seed.min())]
    g = sub[sub.controller == sub.controller.iloc[0]].reset_index(drop=True)
    first = g.iloc[0]
    row = ep[(ep.curve == curve) & (ep.seed == first.seed) & (ep.controller == first.controller)].iloc[0]
    cols = {c: g[c].to_numpy() for c in g.columns}
    k = int(np.searchsorted(cols["step"], min(step, int(cols["step"].max()))))
    fig, ax = plt.subplots(figsize=(6.4, 4.6))
    scene = Scene(ax, Geometry.from_config(row), reference(cols), status=False)
    scene.show(cols, k)
    ax.set_title(f"{curve}, {first.controller}, t = {cols['t'][k]:.1f} s, flow {cols['flow_speed'][k]:+.1f} px/s",
                 fontsize=9)
    save(fig, out, "snapshot")


def poiseuille(ep: pd.DataFrame, out: Path) -> None:
    """The flow profile across the channel at the runs' own bounds of the centreline speed."""
    half = float(ep["flow.half_width"].iloc[0])
    if "flow.u_max" not in ep or ep["flow.u_max"].isna().all():
        print("poiseuille: the runs have no time-varying flow (flow.u_max): not drawn")
        return
    u_max = float(ep["flow.u_max"].dropna().iloc[0])
    y = np.linspace(-half, half, 201)
    fig, ax = plt.subplots(figsize=(4, 4))
    profile = np.array([poiseuille_profile(v / half) for v in y])
    for u in (u_max, u_max / 2, -u_max):
        ax.plot(u * profile, y, label=f"u_k = {u:+.1f} px/s")
    ax.axvline(0, color="k", lw=0.5)
    ax.set_xlabel("flow speed along the channel (px/s)")
    ax.set_ylabel("y (px)")
    ax.set_title("Poiseuille profile")
    ax.legend(fontsize=7)
    save(fig, out, "poiseuille")


def draw_tables(roots, tables: Path | None, method: str = "resrl", controllers=tuple(ORDER),
                curves=tuple(CURVES)) -> pd.DataFrame:
    """The comparison table into `tables` (None: not written); returns it."""
    comp = comparison_cells(comparison(collect(*roots), method, list(controllers), list(curves), failed_jobs(roots)))
    if tables is not None:
        write(comp, tables / "comparison", comparison_legend(method))
    return comp


def draw_figures(roots, out: Path) -> None:
    """The figures (Fig. 6 and 7, the snapshot, the flow profile) into `out`."""
    sns.set_theme(style="whitegrid", context="paper")
    ep = collect(*roots)
    tr = traces(roots)
    quantitative(ep, out)
    poiseuille(ep, out)
    if not tr.empty:
        rollouts(tr, float(ep["task.max_cte"].iloc[0]), out)
        snapshot(tr, ep, out)


STUDIES = (
    Study("main_table", "the main comparison: PID, MPC, flow-aware MPC, ResRL-MPC x 3 curves x 20 seeds",
          tables=lambda results, out: draw_tables([results / "main_table"], out),
          figures=lambda results, out: draw_figures([results / "main_table"], out),
          sweep="runs/main_table", publish=Publish(trace_seeds=(0,))),
)


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("roots", nargs="+", help="run or sweep directories of the per-curve comparison")
    p.add_argument("--tables", type=Path, help="write the table here")
    p.add_argument("--figures", type=Path, help="draw the figures here")
    p.add_argument("--method", default="resrl")
    p.add_argument("--controllers", default=",".join(ORDER))
    p.add_argument("--curves", default=",".join(CURVES))
    args = p.parse_args()
    if args.tables is not None or args.figures is None:
        print(draw_tables(args.roots, args.tables, args.method, args.controllers.split(","), args.curves.split(","))
              .to_markdown(index=False))
    if args.figures is not None:
        draw_figures(args.roots, args.figures)
        print(f"wrote {', '.join(WRITTEN)} (PNG + PDF) to {args.figures}")


if __name__ == "__main__":
    main()
