"""The held-out generalisation set's table and figure, from its episode rows.

    python -m analysis generalisation tables|figures [--out DIR]   (from analysis/results)

Per unseen curve and controller (20 seeds, the paper's flow): success, completion time and CTE
over successes, progress, with 95% bootstrap CIs, and the paired-seed probabilities that
ResRL-MPC beats each baseline (as in the main comparison); the figure shows success and
CTE_succ per curve and controller with their CIs.
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import pandas as pd  # noqa: E402
import seaborn as sns  # noqa: E402

from analysis.collect import collect, failed_jobs, swept  # noqa: E402
from analysis.render import bars, comparison_cells, comparison_legend, save, write  # noqa: E402
from analysis.stats import comparison  # noqa: E402
from analysis.study import Study  # noqa: E402

CURVES = swept("generalisation", "curve")
CONTROLLERS = swept("generalisation", "controller")


def draw(roots, tables: Path | None, figures: Path | None) -> pd.DataFrame:
    """The table into `tables` and the figure into `figures` (None: not drawn); returns the table."""
    sns.set_theme(style="whitegrid", context="paper")
    df = collect(*roots)
    curves = [c for c in CURVES if c in set(df.curve)]
    table = comparison_cells(comparison(df, "resrl", CONTROLLERS, curves, failed_jobs(roots)))
    if tables is not None:
        write(table, tables / "generalisation",
              comparison_legend("resrl") + " Curves none of the controllers was tuned or trained on.")
    if figures is None:
        return table
    order = [c for c in CONTROLLERS if c in set(df.controller)]
    fig, axes = plt.subplots(1, 2, figsize=(11, 3.4))
    for ax, (col, label, data) in zip(axes, (("success", "success rate", df),
                                             ("cte_mean", "CTE over successes (px)", df[df.success == 1]))):
        bars(ax, data, "curve", col, curves, hue="controller", hue_order=order, key="generalisation")
        ax.set_title(label, fontsize=9)
        ax.set_xlabel("")
        ax.tick_params(axis="x", labelsize=7)
    handles, labels = axes[0].get_legend_handles_labels()  # one legend, above the panels, off the bars
    fig.legend(handles, labels, loc="upper center", ncol=len(labels), fontsize=8, frameon=False)
    fig.tight_layout(rect=(0, 0, 1, 0.92))
    save(fig, figures, "generalisation")
    return table


STUDIES = (
    Study("generalisation", "4 controllers x 6 unseen curves x 20 seeds",
          tables=lambda results, out: draw([results / "generalisation"], out, None),
          figures=lambda results, out: draw([results / "generalisation"], None, out), sweep="runs/generalisation"),
)
