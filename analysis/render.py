"""Rendering, once for every study: a table as Markdown and LaTeX, a figure as PNG and PDF, and
the figures' shared pieces (a grid of panels, a line with its interval band).

Both writers give the same bytes for the same input (no dates in the PDF), so `make tables
figures` on a fresh clone redraws the committed files exactly.
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import pandas as pd  # noqa: E402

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

    from analysis.stats import bootstrap_ci, keyed_rng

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
