"""The paper's tables from run files: per-curve comparison and alpha sweep, with 95% bootstrap
confidence intervals over seeds and, for success and CTE, the probability that a method beats
each baseline on paired seeds. Missing or failed cells of the expected grid are reported as such.

    python -m analysis.tables runs/main_table [--sweep runs/alpha_sweep] --out tables/ [--method resrl]
"""

from __future__ import annotations

import argparse
import zlib
from pathlib import Path

import numpy as np
import pandas as pd

from analysis.collect import collect

METRICS = {"success": "success", "time_succ": "completion_time_s", "cte_succ": "cte_mean", "progress": "progress"}
SUCCESS_ONLY = ("time_succ", "cte_succ")
N_BOOT = 2000


def keyed_rng(*key, seed: int = 0) -> np.random.Generator:
    """A bootstrap stream named by what it is for (`key`, any repr-able values): a cell's
    intervals do not move when other cells come, go or reorder."""
    return np.random.default_rng(np.random.SeedSequence([seed, zlib.crc32(repr(key).encode())]))


def cell_rng(seed: int, cell: pd.DataFrame) -> np.random.Generator:
    """The bootstrap stream of one cell, from the seed and what the cell is (curve, controller and,
    where it has one, alpha): a cell's intervals do not move when other cells come, go or reorder,
    and the same episodes get the same intervals in every table."""
    alphas = cell["controller.alpha"].dropna().unique() if "controller.alpha" in cell else []
    key = (str(cell.curve.iloc[0]), str(cell.controller.iloc[0]), round(float(alphas[0]), 6) if len(alphas) == 1 else None)
    return keyed_rng(*key, seed=seed)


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
    episodes = episodes.sort_values("seed", kind="stable") if "seed" in episodes else episodes  # resamples index rows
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
    rows = []
    for curve in curves:
        for ctl in controllers:
            cell = df[(df.curve == curve) & (df.controller == ctl)]
            row = {"curve": curve, "controller": ctl}
            if any(f[:2] == (ctl, curve) for f in failed):
                row["status"] = "failed"
            elif cell.empty:
                row["status"] = "missing"
            else:
                rng = cell_rng(seed, cell)
                row |= {"status": "ok", **cell_stats(cell, rng)}
                base_rows = df[(df.curve == curve) & (df.controller == method)]
                if ctl != method and not base_rows.empty:
                    row["p_success_method_better"] = paired_win_probability(base_rows, cell, "success", True, rng)
                    row["p_cte_method_better"] = paired_win_probability(base_rows, cell, "cte_mean", False, rng)
            rows.append(row)
    return pd.DataFrame(rows)


def alpha_sweep(df: pd.DataFrame, alphas: list[float], failed: set, seed: int = 0) -> pd.DataFrame:
    """One row per expected alpha (ResRL-MPC on clover); alphas with no episodes are missing or failed."""
    sub = df[(df.controller == "resrl") & (df.curve == "clover")] if "controller.alpha" in df else df.iloc[:0]
    failed_alphas = [a for ctl, curve, a in failed if ctl == "resrl" and curve == "clover" and a is not None]
    rows = []
    for alpha in sorted(set(alphas) | set(sub.get("controller.alpha", pd.Series(dtype=float)).dropna())):
        cell = sub[np.isclose(sub["controller.alpha"], alpha)] if len(sub) else sub
        if not cell.empty:
            rows.append({"alpha": alpha, "status": "ok", **cell_stats(cell, cell_rng(seed, cell))})
        else:
            rows.append({"alpha": alpha, "status": "failed" if np.isclose(failed_alphas, alpha).any() else "missing"})
    return pd.DataFrame(rows)


def failed_jobs(roots) -> set:
    """(controller, curve, alpha or None) of the jobs that left an error.txt, from their .hydra files
    (or, without those, from the job directory's name N_controller_curve)."""
    from omegaconf import OmegaConf

    out = set()
    for root in roots:
        for listed in Path(root).rglob("failed.csv"):  # a published study's record of its failed jobs
            for row in pd.read_csv(listed).itertuples():
                out.add((row.controller, row.curve, None if pd.isna(row.alpha) else float(row.alpha)))
        for err in Path(root).rglob("error.txt"):
            hydra_dir = err.parent / ".hydra"
            if (hydra_dir / "hydra.yaml").exists() and (hydra_dir / "config.yaml").exists():
                choices = OmegaConf.load(hydra_dir / "hydra.yaml").hydra.runtime.choices
                alpha = OmegaConf.select(OmegaConf.load(hydra_dir / "config.yaml"), "controller.alpha")
                out.add((choices.controller, choices.curve, None if alpha is None else float(alpha)))
                continue
            parts = err.parent.name.split("_")
            if len(parts) >= 3:
                out.add(("_".join(parts[1:-1]), parts[-1], None))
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
    p.add_argument("roots", nargs="+", help="run or sweep directories of the per-curve comparison")
    p.add_argument("--sweep", nargs="*", default=[], help="the alpha sweep's directories (its table comes from these only)")
    p.add_argument("--alphas", default="0.05,0.15,0.30", help="the alpha sweep's expected grid")
    p.add_argument("--out", default="tables")
    p.add_argument("--method", default="resrl")
    p.add_argument("--controllers", default="pid,mpc,mpc_measured,resrl")
    p.add_argument("--curves", default="circle,clover,square")
    args = p.parse_args()
    out = Path(args.out)
    df = collect(*args.roots)
    comp = fmt(comparison(df, args.method, args.controllers.split(","), args.curves.split(","), failed_jobs(args.roots)))
    write(comp, out / "comparison", legend(args.method))
    print(comp.to_markdown(index=False))
    sweep_roots = [r for r in args.sweep if Path(r).exists()]
    if args.sweep:
        # a sweep whose jobs have not written yet still gets its grid, every cell missing
        sdf = collect(*sweep_roots) if any(Path(r).rglob("episodes.csv") for r in sweep_roots) else df.iloc[:0]
        sweep = fmt(alpha_sweep(sdf, [float(a) for a in args.alphas.split(",")], failed_jobs(sweep_roots)))
        write(sweep, out / "alpha_sweep", legend())
        print()
        print(sweep.to_markdown(index=False))


if __name__ == "__main__":
    main()
