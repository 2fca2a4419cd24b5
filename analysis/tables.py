"""The paper's tables from run files: per-curve comparison and alpha sweep, with 95% bootstrap
confidence intervals over seeds and, for success and CTE, the probability that a method beats
each baseline on paired seeds. Missing or failed cells of the expected grid are reported as such.

    python -m analysis.tables runs/<sweep dirs> --out tables/ [--method resrl]
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
import pandas as pd

from analysis.collect import collect

METRICS = {"success": "success", "time_succ": "completion_time_s", "cte_succ": "cte_mean", "progress": "progress"}
SUCCESS_ONLY = ("time_succ", "cte_succ")
N_BOOT = 2000


def bootstrap_ci(values: np.ndarray, rng: np.random.Generator, n_boot: int = N_BOOT) -> tuple[float, float, float]:
    """Mean and 95% percentile-bootstrap interval of `values` (NaN when empty)."""
    v = np.asarray(values, dtype=float)
    v = v[~np.isnan(v)]
    if len(v) == 0:
        return np.nan, np.nan, np.nan
    means = v[rng.integers(0, len(v), size=(n_boot, len(v)))].mean(axis=1)
    return float(v.mean()), float(np.percentile(means, 2.5)), float(np.percentile(means, 97.5))


def cell_stats(episodes: pd.DataFrame, rng: np.random.Generator) -> dict:
    """n and each metric with its CI for one cell (time and CTE over successful episodes)."""
    out = {"n": len(episodes)}
    ok = episodes[episodes.success == 1]
    for name, col in METRICS.items():
        src = ok if name in SUCCESS_ONLY else episodes
        out[name], out[f"{name}_lo"], out[f"{name}_hi"] = bootstrap_ci(src[col].to_numpy(), rng)
    return out


def paired_win_probability(method: pd.DataFrame, base: pd.DataFrame, col: str, higher_is_better: bool,
                           rng: np.random.Generator, n_boot: int = N_BOOT) -> float:
    """P(method's mean beats the baseline's) over bootstrap resamples of the seeds both ran."""
    m = method.set_index("seed")[col]
    b = base.set_index("seed")[col]
    seeds = m.index.intersection(b.index)
    if len(seeds) == 0:
        return np.nan
    diff = (m.loc[seeds] - b.loc[seeds]).to_numpy(dtype=float)
    if not higher_is_better:
        diff = -diff
    diff = np.nan_to_num(diff)  # an unsuccessful episode's CTE is scored by its whole-episode mean
    means = diff[rng.integers(0, len(diff), size=(n_boot, len(diff)))].mean(axis=1)
    return float(np.mean(means > 0) + 0.5 * np.mean(means == 0))


def comparison(df: pd.DataFrame, method: str, controllers: list[str], curves: list[str], failed: set, seed: int = 0) -> pd.DataFrame:
    rng = np.random.default_rng(seed)
    rows = []
    for curve in curves:
        for ctl in controllers:
            cell = df[(df.curve == curve) & (df.controller == ctl)]
            row = {"curve": curve, "controller": ctl}
            if (ctl, curve) in failed:
                row["status"] = "failed"
            elif cell.empty:
                row["status"] = "missing"
            else:
                row |= {"status": "ok", **cell_stats(cell, rng)}
                base_rows = df[(df.curve == curve) & (df.controller == method)]
                if ctl != method and not base_rows.empty:
                    row["p_success_method_better"] = paired_win_probability(base_rows, cell, "success", True, rng)
                    row["p_cte_method_better"] = paired_win_probability(base_rows, cell, "cte_mean", False, rng)
            rows.append(row)
    return pd.DataFrame(rows)


def alpha_sweep(df: pd.DataFrame, seed: int = 0) -> pd.DataFrame:
    rng = np.random.default_rng(seed)
    sub = df[(df.controller == "resrl") & (df.curve == "clover")]
    rows = [{"alpha": a, **cell_stats(g, rng)} for a, g in sub.groupby("controller.alpha")]
    return pd.DataFrame(rows)


def failed_jobs(roots) -> set:
    """(controller, curve) of jobs that left an error.txt (from their .hydra/overrides or dir name)."""
    out = set()
    for root in roots:
        for err in Path(root).rglob("error.txt"):
            parts = err.parent.name.split("_")
            if len(parts) >= 3:
                out.add(("_".join(parts[1:-1]), parts[-1]))
    return out


def fmt(table: pd.DataFrame) -> pd.DataFrame:
    """Metric columns as 'mean [lo, hi]'; status text for missing and failed cells."""
    out = table[[c for c in table.columns if c in ("curve", "controller", "alpha", "n")]].copy()
    if "n" in out:
        out["n"] = [str(int(v)) if pd.notna(v) else "" for v in table["n"]]
    for name in METRICS:
        if name in table:
            out[name] = [
                f"{m:.3f} [{lo:.3f}, {hi:.3f}]" if not np.isnan(m) else "-"
                for m, lo, hi in zip(table[name], table[f"{name}_lo"], table[f"{name}_hi"])
            ]
    for c in ("p_success_method_better", "p_cte_method_better"):
        if c in table:
            out[c] = [f"{v:.2f}" if pd.notna(v) else "" for v in table[c]]
    if "status" in table:
        for i, st in enumerate(table.status):
            if st != "ok":
                for name in METRICS:
                    out.loc[out.index[i], name] = st
    return out


def legend(method: str | None = None) -> str:
    """What the columns mean; written under the Markdown table and as the LaTeX caption."""
    text = (f"Mean [95% percentile-bootstrap CI over seeds, {N_BOOT} resamples]. time_succ (s) and "
            "cte_succ (px, mean |CTE| over the episode) over successful episodes only; progress is the "
            "fraction of waypoints reached.")
    if method:
        text += (f" p_success_method_better / p_cte_method_better: the probability, over bootstrap resamples of the "
                 f"paired seeds, that {method}'s mean success is higher (mean CTE lower, every episode counted) than "
                 "the row's; ties count one half, so 0.50 when both succeed on every seed.")
    return text


def _latex_escape(text: str) -> str:
    return "".join({"%": r"\%", "_": r"\_", "&": r"\&", "#": r"\#", "$": r"\$"}.get(ch, ch) for ch in text)


def write(table: pd.DataFrame, stem: Path, note: str = "") -> None:
    stem.parent.mkdir(parents=True, exist_ok=True)
    stem.with_suffix(".md").write_text(table.to_markdown(index=False) + "\n" + (f"\n{note}\n" if note else ""))
    # booktabs rules; cells, headers and caption escaped so that the file compiles (_ and % abound)
    style = table.style.hide(axis="index").format(escape="latex").format_index(escape="latex", axis=1)
    latex = style.to_latex(hrules=True, caption=_latex_escape(note) if note else None)
    stem.with_suffix(".tex").write_text(latex)


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("roots", nargs="+")
    p.add_argument("--out", default="tables")
    p.add_argument("--method", default="resrl")
    p.add_argument("--controllers", default="pid,mpc,mpc_measured,resrl")
    p.add_argument("--curves", default="circle,clover,square")
    args = p.parse_args()
    df = collect(*args.roots)
    out = Path(args.out)
    comp = fmt(comparison(df, args.method, args.controllers.split(","), args.curves.split(","), failed_jobs(args.roots)))
    write(comp, out / "comparison", legend(args.method))
    print(comp.to_markdown(index=False))
    if "controller.alpha" in df and ((df.controller == "resrl") & (df.curve == "clover")).any():
        sweep = fmt(alpha_sweep(df))
        write(sweep, out / "alpha_sweep", legend())
        print()
        print(sweep.to_markdown(index=False))


if __name__ == "__main__":
    main()
