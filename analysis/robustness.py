"""The robustness study's table and figure, from its episode rows (analysis/results/robustness).

    python -m analysis robustness tables|figures [--out DIR]   (from analysis/results)

Per stress axis and level (one axis varied at a time from the paper's conditions; `nominal` is
the reference) and controller, over both curves and their 20 seeds each (40 episodes): success
with its 95% bootstrap CI, failures (|CTE| > e_max) and truncations (the step budget) apart, the
paired differences against the MPC on the same (curve, seed) episodes for success and for the
whole-episode mean CTE with their CIs, and completion time and CTE over successes. The figure
has one panel per axis: success vs level per controller with CI bands, and a second row with the
completion time over successes.
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402
import seaborn as sns  # noqa: E402

from analysis.collect import collect, swept  # noqa: E402
from analysis.render import band, ci_cells, facets, save, write  # noqa: E402
from analysis.stats import N_BOOT, bootstrap_ci, keyed_rng, paired_bootstrap_ci  # noqa: E402
from analysis.study import Publish, Study  # noqa: E402
from micropush.task.pushing import FAILED  # noqa: E402

CONTROLLERS = swept("robustness", "controller")
# each axis in the figure's order, its label, and the level the paper's conditions correspond to
AXES = {
    "flow_scale": ("flow scale (x the paper's bounds and noise)", 1.0),
    "constant_flow": ("constant flow speed (px/s)", None),
    "turning_flow": ("flow direction varies (+-45 deg)", None),
    "latency": ("command latency (steps of 1/60 s)", 0.0),
    "gain": ("actuation gain (true / nominal)", 1.0),
    "noise": ("position noise sigma_p (px)", 0.25),
    "cell_radius": ("true cell radius (px; believed 10)", 10.0),
    "friction": ("contact friction (x nominal)", 1.0),
}
BASE = "mpc"
COLS = 4  # stress axes per row of the figure


def table(df: pd.DataFrame) -> pd.DataFrame:
    rows = []
    levels = df[["stress.axis", "stress.level"]].drop_duplicates()
    order = {a: i for i, a in enumerate(["nominal", *AXES])}
    levels = levels.assign(o=levels["stress.axis"].map(order).fillna(99)).sort_values(["o", "stress.level"])
    for axis, level in levels[["stress.axis", "stress.level"]].itertuples(index=False):
        at = df[(df["stress.axis"] == axis) & (df["stress.level"] == level)]
        base = at[at.controller == BASE]
        for ctl in [c for c in CONTROLLERS if c in set(at.controller)]:
            cell = at[at.controller == ctl].sort_values(["curve", "seed"])
            rng = keyed_rng(axis, float(level), ctl)
            ok = cell[cell.success == 1]
            row = {"axis": axis, "level": level, "controller": ctl, "n": len(cell),
                   "failures": int(cell.outcome.isin(FAILED).sum()),  # invalid (a non-finite state) included
                   "truncations": int((cell.outcome == "truncated").sum())}
            row["success"], row["success_lo"], row["success_hi"] = bootstrap_ci(cell.success.to_numpy(), rng)
            if ctl != BASE and not base.empty:
                for name, col in (("d_success", "success"), ("d_cte", "cte_mean")):
                    row[name], row[f"{name}_lo"], row[f"{name}_hi"] = paired_bootstrap_ci(cell, base, col, rng)
            for name, col in (("time_succ", "completion_time_s"), ("cte_succ", "cte_mean")):
                row[name], row[f"{name}_lo"], row[f"{name}_hi"] = bootstrap_ci(ok[col].to_numpy(), rng)
            rows.append(row)
    return pd.DataFrame(rows)


def shown(t: pd.DataFrame) -> pd.DataFrame:
    def ci(name, digits=2, sign=False):
        return ci_cells(t, name, digits, sign)

    return pd.DataFrame({
        "axis": t.axis, "level": [f"{v:g}" for v in t.level], "controller": t.controller, "n": t.n,
        "success": ci("success"), "fail / trunc": [f"{f} / {r}" for f, r in zip(t.failures, t.truncations)],
        "success - mpc": ci("d_success", sign=True), "CTE - mpc (px)": ci("d_cte", 3, sign=True),
        "time_succ (s)": ci("time_succ", 1), "cte_succ (px)": ci("cte_succ", 3),
    })


LEGEND = (f"Per stress level and controller, clover and square x 20 seeds (n episodes). Mean [95% percentile-bootstrap "
          f"CI, {N_BOOT} resamples]. fail / trunc: episodes ended by |CTE| > 10 px / by the 3000-step budget. "
          "success - mpc and CTE - mpc: paired differences from the MPC on the same (curve, seed) episodes (CTE: mean "
          "|CTE| over the whole episode, every episode counted; negative is better). time_succ and cte_succ over "
          "successful episodes only. One axis varies at a time; every other value is the paper's (stress=nominal).")


def figure(t: pd.DataFrame, out: Path) -> None:
    axes_present = [a for a in AXES if a in set(t.axis)]
    nominal = t[t.axis == "nominal"]
    # a grid readable at page width: COLS stress axes per band, each band a success row over a time row
    cols = min(COLS, len(axes_present))
    bands = -(-len(axes_present) // cols)
    fig, grid = facets(2 * bands, cols, (2.9, 2.45), sharey="row")
    for ax in grid.flat[2 * bands * cols:]:
        ax.axis("off")
    for j in range(len(axes_present), bands * cols):  # the last band's empty places
        for i in range(2):
            grid[2 * (j // cols) + i, j % cols].axis("off")
    palette = dict(zip(CONTROLLERS, sns.color_palette(n_colors=len(CONTROLLERS))))
    for j, axis in enumerate(axes_present):
        label, at_nominal = AXES[axis]
        sub = t[t.axis == axis]
        for i, (col, ylabel) in enumerate((("success", "success rate"), ("time_succ", "completion time (s)"))):
            ax = grid[2 * (j // cols) + i, j % cols]
            for ctl in CONTROLLERS:
                c = sub[sub.controller == ctl].sort_values("level")
                n = nominal[nominal.controller == ctl]
                if at_nominal is not None and not n.empty:  # the paper's conditions are this axis's reference level
                    c = pd.concat([n.assign(level=at_nominal), c]).sort_values("level")
                elif not n.empty:
                    ax.axhline(float(n[col].iloc[0]), color=palette[ctl], ls=":", lw=0.8)
                if c.empty:
                    continue
                x = np.arange(len(c)) if axis == "turning_flow" else c.level.to_numpy(dtype=float)
                band(ax, x, c[col], c[f"{col}_lo"], c[f"{col}_hi"], palette[ctl], ctl)
            if axis == "turning_flow":
                ax.set_xticks([0], ["turning"])
                ax.set_xlim(-0.5, 0.5)
            if i == 0:
                ax.set_title(label, fontsize=8)
                ax.set_ylim(-0.05, 1.05)
            if j % cols == 0:
                ax.set_ylabel(ylabel)
    handles, labels = grid[0, 0].get_legend_handles_labels()  # one legend, below the panels, off the data
    fig.legend(handles, labels, loc="lower center", ncol=len(labels), fontsize=8, frameon=False, bbox_to_anchor=(0.5, 0.018))
    fig.text(0.5, 0.005, "dotted: the same controller under the paper's time-varying flow", ha="center", fontsize=7)
    fig.tight_layout(rect=(0, 0.045, 1, 1))
    save(fig, out, "robustness")


def draw(roots, tables: Path | None, figures: Path | None) -> pd.DataFrame:
    """The table into `tables` and the figure into `figures` (None: not drawn); returns the table."""
    sns.set_theme(style="whitegrid", context="paper")
    t = table(collect(*roots))
    if tables is not None:
        write(shown(t), tables / "robustness", LEGEND)
    if figures is not None:
        figure(t, figures)
    return shown(t)


STUDIES = (
    Study("robustness", "4 controllers x clover, square x 21 stress levels x 20 seeds",
          tables=lambda results, out: draw([results / "robustness"], out, None),
          figures=lambda results, out: draw([results / "robustness"], None, out),
          sweep="runs/robustness", publish=Publish(format="parquet")),
)
