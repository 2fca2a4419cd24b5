"""figures/curves.png/.pdf: every parametric curve option with its default parameters, its start
waypoint and direction of travel (drawn from the configs, not from results).

    python -m analysis curves figures [--out DIR]
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from hydra.utils import instantiate  # noqa: E402

from analysis.render import save  # noqa: E402
from analysis.study import Study  # noqa: E402
from micropush.config import CONF_DIR, compose_config  # noqa: E402


def draw(out: Path) -> None:
    """Every built-in curve of conf/curve with its start and direction, into `out`."""
    names = sorted(f.stem for f in (Path(CONF_DIR) / "curve").glob("*.yaml") if f.stem != "file")
    fig, axes = plt.subplots(2, (len(names) + 1) // 2, figsize=(2.6 * ((len(names) + 1) // 2), 5.4), squeeze=False)
    for ax, name in zip(axes.flat, names):
        cfg = compose_config([f"curve={name}"]).curve
        w = instantiate(cfg)
        ring = np.vstack([w, w[:1]])
        ax.plot(ring[:, 0], ring[:, 1], lw=1, color="tab:blue")
        ax.plot(*w[0], "o", color="tab:green", ms=5)
        d = w[3] - w[0]
        ax.annotate("", xy=w[0] + 2.5 * d, xytext=w[0], arrowprops={"arrowstyle": "->", "color": "tab:green", "lw": 1.5})
        params = ", ".join(f"{k}={v:g}" for k, v in cfg.items() if k not in ("_target_", "n_waypoints"))
        ax.set_title(f"curve={name}\n{params}", fontsize=7)
        ax.set_aspect("equal")
        ax.set_xlim(-200, 200)
        ax.set_ylim(-200, 200)
        ax.tick_params(labelsize=6)
    for ax in list(axes.flat)[len(names):]:
        ax.axis("off")
    fig.suptitle("reference curves (workspace [-200, 200]^2 px; start waypoint and direction in green)", fontsize=8)
    fig.tight_layout()
    save(fig, out, "curves")


def _figures(results: Path, out: Path) -> None:
    matplotlib.rcdefaults()  # drawn in matplotlib's own style, not the seaborn theme of the studies before it
    draw(out)


STUDIES = (Study("curves", "the reference curves of conf/curve (no experiment)", figures=_figures),)
