"""The paper's figures from run files (PNG and PDF): seaborn / matplotlib, seconds to redraw.

    python -m analysis.figures --runs <eval sweep dirs> --out figures/
    (make figures: --runs analysis/results/main_table; the alpha sweep's training figure is
    analysis.alpha_sweep's)

- quantitative: success, completion time, CTE and progress per curve and controller, 95% CIs;
- rollouts: per curve, reference (dashed) and executed cell paths per controller; tracking error
  with the failure threshold, flow speed and cell speed over time (one seed);
- snapshot: one instant of an episode, drawn by the viewer's scene (micropush.scene);
- poiseuille: the flow profile across the channel at the bounds of the centreline speed.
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

from analysis.collect import collect  # noqa: E402
from analysis.render import WRITTEN, band, bars, facets, save  # noqa: E402
from micropush.scene import Geometry, Scene, reference  # noqa: E402  (the viewer's scene)
from micropush.sim.channel import poiseuille_profile  # noqa: E402  (the one formula; no simulator)

ORDER = ["pid", "mpc", "mpc_measured", "resrl"]
CURVES = ["circle", "clover", "square"]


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
    (micropush.scene) to the sizes in the episode's result row."""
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
    half = float(ep["flow.half_width"].iloc[0]) if "flow.half_width" in ep else 200.0
    u_max = float(ep["flow.u_max"].dropna().iloc[0]) if "flow.u_max" in ep and ep["flow.u_max"].notna().any() else 10.8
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


SEED_STYLES = (("-", "o"), ("--", "s"), (":", "^"), ("-.", "D"))  # line style and marker of a group's n-th training


def validation_curves(logs: dict[str, pd.DataFrame], out: Path, name: str, note: str, group=None) -> None:
    """The paired validation of trainings (eval.csv rows with val_* columns, micropush.learn.validation):
    success, CTE and completion-time differences from the MPC alone, with their 95% intervals; the
    MPC alone is zero. `logs`: label -> log; `group(label)`: what trainings share a colour (their
    training seeds, told apart by line style and marker); None: a colour each."""
    group = group or (lambda label: label)
    metrics = (("success", "success - MPC"), ("cte", "mean |CTE| - MPC (px)"), ("time", "completion time - MPC (s)"))
    fig, axes = plt.subplots(1, 3, figsize=(12.5, 3.4))
    groups = list(dict.fromkeys(group(label) for label in logs))
    colours = dict(zip(groups, sns.color_palette("tab10", n_colors=max(len(groups), 1))))
    seen: dict[str, int] = {}
    for label, log in logs.items():
        g = group(label)
        ls, marker = SEED_STYLES[seen.setdefault(g, 0) % len(SEED_STYLES)]
        seen[g] += 1
        for ax, (m, _) in zip(axes, metrics):
            x = log.step / 1000
            band(ax, x, log[f"val_{m}_diff"], log[f"val_{m}_diff_lo"], log[f"val_{m}_diff_hi"], colours[g], label,
                 ms=2.5, alpha=0.08, ls=ls, marker=marker)
    for ax, (_, title) in zip(axes, metrics):
        ax.axhline(0.0, color="0.3", lw=1.0, ls=":", label="MPC alone")
        ax.set_title(title, fontsize=9)
        ax.set_xlabel("training steps (thousands)")
    handles, labels = axes[0].get_legend_handles_labels()
    rows = -(-len(labels) // 6)  # the legend below the panels, six entries a row
    fig.legend(handles, labels, loc="lower center", ncol=min(len(labels), 6), fontsize=7, frameon=False,
               bbox_to_anchor=(0.5, 0.035))
    fig.text(0.5, 0.005, note, ha="center", fontsize=7)
    fig.tight_layout(rect=(0, 0.04 + 0.045 * rows, 1, 1))
    save(fig, out, name)


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--runs", nargs="+", required=True, help="evaluation run or sweep directories")
    p.add_argument("--out", default="figures")
    args = p.parse_args()
    draw(args.runs, Path(args.out))
    print(f"wrote {', '.join(WRITTEN)} (PNG + PDF) to {args.out}")


def draw(roots, out: Path) -> None:
    """The main comparison's figures (Fig. 6 and 7, the snapshot, the flow profile) into `out`."""
    sns.set_theme(style="whitegrid", context="paper")
    ep = collect(*roots)
    tr = traces(roots)
    quantitative(ep, out)
    poiseuille(ep, out)
    if not tr.empty:
        rollouts(tr, float(ep["task.max_cte"].iloc[0]), out)
        snapshot(tr, ep, out)


if __name__ == "__main__":
    main()
