"""Rendering, once for every study: a table as Markdown and LaTeX, a figure as PNG and PDF, and
the figures' shared pieces (a grid of panels, a line with its interval band, bars with the
tables' intervals, a training's validation curves, the per-curve comparison's cells).

Both writers give the same bytes for the same input (no dates in the PDF), so `make tables
figures` on a fresh clone redraws the committed files exactly.
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import pandas as pd  # noqa: E402

from analysis.stats import METRICS, N_BOOT, bootstrap_ci, keyed_rng  # noqa: E402

WRITTEN: list[str] = []  # the figures saved by this process, by name


def _latex_escape(text: str) -> str:
    return "".join({"%": r"\%", "_": r"\_", "&": r"\&", "#": r"\#", "$": r"\$"}.get(ch, ch) for ch in text)


def write(table: pd.DataFrame, stem: Path, note: str = "") -> None:
    """`table` as stem.md (with `note` under it) and stem.tex (booktabs, `note` as its caption)."""
    stem.parent.mkdir(parents=True, exist_ok=True)
    stem.with_suffix(".md").write_text(table.to_markdown(index=False) + "\n" + (f"\n{note}\n" if note else ""))
    # booktabs rules; cells, headers and caption escaped so that the file compiles (_ and % abound)
    style = table.style.hide(axis="index").format(escape="latex").format_index(escape="latex", axis=1)
    latex = style.to_latex(hrules=True, caption=_latex_escape(note) if note else None)
    stem.with_suffix(".tex").write_text(latex)


def save(fig, out: Path, name: str) -> None:
    """`fig` as out/name.png (150 dpi) and out/name.pdf, cropped to what is drawn; closes it."""
    out.mkdir(parents=True, exist_ok=True)
    WRITTEN.append(name)
    for ext in ("png", "pdf"):
        # no creation date in the PDF: the same runs give byte-identical figures
        fig.savefig(out / f"{name}.{ext}", dpi=150, bbox_inches="tight",
                    metadata={"CreationDate": None} if ext == "pdf" else None)
    plt.close(fig)


def facets(rows: int, cols: int, panel: tuple[float, float], **kw):
    """A figure of rows x cols panels, each `panel` (width, height) inches; the grid is 2-D always."""
    return plt.subplots(rows, cols, figsize=(panel[0] * cols, panel[1] * rows), squeeze=False, **kw)


def band(ax, x, y, lo, hi, color, label=None, lw: float = 1.2, ms: float = 3, alpha: float = 0.15, ls: str = "-",
         marker: str = "o") -> None:
    """A mean line with markers over its interval [lo, hi], shaded in the line's colour."""
    ax.plot(x, y, marker=marker, ms=ms, lw=lw, ls=ls, color=color, label=label)
    ax.fill_between(x, lo, hi, color=color, alpha=alpha, lw=0)


def bars(ax, data: pd.DataFrame, x: str, y: str, order: list, hue: str | None = None, hue_order: list | None = None,
         key: str = "") -> None:
    """Grouped bars of the mean of `y` per `x` (and `hue`), each with the 95% interval of
    analysis.stats.bootstrap_ci (the tables' intervals: one engine), drawn from its own keyed
    stream; in seaborn's colours, a legend entry per hue."""
    import numpy as np
    import seaborn as sns

    groups = hue_order if hue is not None else [None]
    palette = sns.color_palette(n_colors=max(len(groups), len(order)))
    width = 0.8 / len(groups)
    for k, group in enumerate(groups):
        means, lo, hi = [], [], []
        for value in order:
            cell = data[data[x] == value] if group is None else data[(data[x] == value) & (data[hue] == group)]
            m, a, b = bootstrap_ci(cell[y].to_numpy(), keyed_rng(key, y, value, group))
            means, lo, hi = means + [m], lo + [a], hi + [b]
        pos = np.arange(len(order)) + (k - (len(groups) - 1) / 2) * width
        colours = palette[k] if group is not None else [palette[i] for i in range(len(order))]
        m = np.asarray(means)
        err = np.vstack([m - np.asarray(lo), np.asarray(hi) - m])
        ax.bar(pos, m, width=width * 0.95, color=colours, label=group)
        ax.errorbar(pos, m, yerr=np.nan_to_num(err), fmt="none", ecolor="0.25", elinewidth=1.2, capsize=0)
    ax.set_xticks(np.arange(len(order)), [str(v) for v in order])


def ci_cells(t: pd.DataFrame, name: str, digits: int = 2, sign: bool = False, status=None) -> list[str]:
    """The one table-cell format of an estimate: 'mean [lo, hi]' from the columns name, name_lo and
    name_hi of `t`, at `digits` decimals (`sign`: with + on positive numbers); '-' where the mean
    is NaN or `t` has no such column; `status` (per row, optional): a row whose status is not "ok"
    shows it instead (a missing or failed cell)."""
    if name not in t:
        return ["-"] * len(t)
    f = f"{{:{'+' if sign else ''}.{digits}f}}"
    cells = ["-" if pd.isna(m) else f"{f.format(m)} [{f.format(lo)}, {f.format(hi)}]"
             for m, lo, hi in zip(t[name], t[f"{name}_lo"], t[f"{name}_hi"])]
    if status is not None:
        cells = [c if s == "ok" else s for c, s in zip(cells, status)]
    return cells


def comparison_cells(table: pd.DataFrame) -> pd.DataFrame:
    """Metric columns as 'mean [lo, hi]'; status text for missing and failed cells."""
    out = table[[c for c in table.columns if c in ("curve", "controller", "alpha", "n")]].copy()
    if "n" in out:
        out["n"] = [str(int(v)) if pd.notna(v) else "" for v in table["n"]]
    for name in METRICS:
        if name in table:
            out[name] = ci_cells(table, name, 3)
    for c in ("p_success_method_better", "p_cte_method_better"):
        if c in table:
            out[c] = [f"{v:.2f}" if pd.notna(v) else "" for v in table[c]]
    if "status" in table:
        for i, st in enumerate(table.status):
            if st != "ok":
                for name in METRICS:
                    out.loc[out.index[i], name] = st
    return out


def comparison_legend(method: str | None = None) -> str:
    """What the columns mean; written under the Markdown table and as the LaTeX caption."""
    text = (f"Mean [95% percentile-bootstrap CI over seeds, {N_BOOT} resamples]. time_succ (s) and "
            "cte_succ (px, mean |CTE| over the episode) over successful episodes only; progress is the "
            "fraction of waypoints reached.")
    if method:
        text += (f" p_success_method_better / p_cte_method_better: the probability, over bootstrap resamples of the "
                 f"paired seeds, that {method}'s mean success is higher (mean CTE lower, every episode counted) than "
                 "the row's; ties count one half, so 0.50 when both succeed on every seed.")
    return text


SEED_STYLES = (("-", "o"), ("--", "s"), (":", "^"), ("-.", "D"))  # line style and marker of a group's n-th training


def validation_curves(logs: dict[str, pd.DataFrame], out: Path, name: str, note: str, group=None) -> None:
    """The paired validation of trainings (eval.csv rows with val_* columns, micropush.learn.validation):
    success, CTE and completion-time differences from the MPC alone, with their 95% intervals; the
    MPC alone is zero. `logs`: label -> log; `group(label)`: what trainings share a colour (their
    training seeds, told apart by line style and marker); None: a colour each."""
    import seaborn as sns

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
