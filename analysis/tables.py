"""The paper's per-curve comparison from run files, with 95% bootstrap confidence intervals over
seeds and, for success and CTE, the probability that a method beats each baseline on paired
seeds. Missing or failed cells of the expected grid are reported as such. (The alpha sweep's
table is analysis.alpha_sweep's.)

    python -m analysis.tables runs/main_table --out tables/ [--method resrl]
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
import pandas as pd

from analysis.collect import collect
from analysis.render import ci_cells, write
from analysis.stats import N_BOOT, bootstrap_ci, cell_rng, p_mean_better

METRICS = {"success": "success", "time_succ": "completion_time_s", "cte_succ": "cte_mean", "progress": "progress"}
SUCCESS_ONLY = ("time_succ", "cte_succ")


def cell_stats(episodes: pd.DataFrame, rng: np.random.Generator) -> dict:
    """n and each metric with its CI for one cell (time and CTE over successful episodes)."""
    episodes = episodes.sort_values("seed", kind="stable") if "seed" in episodes else episodes  # resamples index rows
    out = {"n": len(episodes)}
    ok = episodes[episodes.success == 1]
    for name, col in METRICS.items():
        src = ok if name in SUCCESS_ONLY else episodes
        out[name], out[f"{name}_lo"], out[f"{name}_hi"] = bootstrap_ci(src[col].to_numpy(), rng)
    return out


def comparison(df: pd.DataFrame, method: str, controllers: list[str], curves: list[str], failed: pd.DataFrame,
               seed: int = 0) -> pd.DataFrame:
    rows = []
    for curve in curves:
        for ctl in controllers:
            cell = df[(df.curve == curve) & (df.controller == ctl)]
            row = {"curve": curve, "controller": ctl}
            if ((failed.controller == ctl) & (failed.curve == curve)).any():
                row["status"] = "failed"
            elif cell.empty:
                row["status"] = "missing"
            else:
                rng = cell_rng(seed, cell)
                row |= {"status": "ok", **cell_stats(cell, rng)}
                base_rows = df[(df.curve == curve) & (df.controller == method)]
                if ctl != method and not base_rows.empty:
                    row["p_success_method_better"] = p_mean_better(base_rows, cell, "success", True, rng)
                    row["p_cte_method_better"] = p_mean_better(base_rows, cell, "cte_mean", False, rng)
            rows.append(row)
    return pd.DataFrame(rows)


FAILED_COLUMNS = ["job", "controller", "curve", "overrides", "reason"]


def failed_jobs(roots) -> pd.DataFrame:
    """The jobs that left an error.txt, one row each: the job's directory name, its controller and
    curve, its own overrides (`overrides.yaml`: whatever keys its sweep varied, a contender, a
    flow scale, an alpha, a snapshot) and the last line of its reason; a published study's
    failed.csv is read back as it is."""
    from omegaconf import OmegaConf

    rows = []
    for root in roots:
        for listed in sorted(Path(root).rglob("failed.csv")):  # a published study's record of its failed jobs
            rows += pd.read_csv(listed).to_dict("records")
        for err in sorted(Path(root).rglob("error.txt")):
            job, hydra_dir = err.parent, err.parent / ".hydra"
            row = {"job": job.name, "overrides": "", "reason": ""}
            if (hydra_dir / "hydra.yaml").exists():
                choices = OmegaConf.load(hydra_dir / "hydra.yaml").hydra.runtime.choices
                row.update(controller=choices.get("controller"), curve=choices.get("curve"))
            else:  # only the directory's name, N_controller_curve
                parts = job.name.split("_")
                row.update(controller="_".join(parts[1:-1]) or None, curve=parts[-1] if len(parts) >= 3 else None)
            if (hydra_dir / "overrides.yaml").exists():
                row["overrides"] = " ".join(map(str, OmegaConf.load(hydra_dir / "overrides.yaml")))
            lines = [line.strip() for line in err.read_text().splitlines() if line.strip()]
            row["reason"] = lines[-1] if lines else ""
            rows.append(row)
    return pd.DataFrame(rows, columns=FAILED_COLUMNS)


def fmt(table: pd.DataFrame) -> pd.DataFrame:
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


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("roots", nargs="+", help="run or sweep directories of the per-curve comparison")
    p.add_argument("--out", default="tables")
    p.add_argument("--method", default="resrl")
    p.add_argument("--controllers", default="pid,mpc,mpc_measured,resrl")
    p.add_argument("--curves", default="circle,clover,square")
    args = p.parse_args()
    print(draw(args.roots, Path(args.out), args.method, args.controllers.split(","), args.curves.split(","))
          .to_markdown(index=False))


def draw(roots, tables: Path | None, method: str = "resrl", controllers=("pid", "mpc", "mpc_measured", "resrl"),
         curves=("circle", "clover", "square")) -> pd.DataFrame:
    """The main comparison's table into `tables` (None: not written); returns it."""
    comp = fmt(comparison(collect(*roots), method, list(controllers), list(curves), failed_jobs(roots)))
    if tables is not None:
        write(comp, tables / "comparison", legend(method))
    return comp


if __name__ == "__main__":
    main()
