"""The paper's alpha sweep (its Tab. II and Fig. 5): the table and the training figure.

    python -m analysis alpha_sweep tables|figures [--out DIR]   (from analysis/results)

From the episode rows of `experiment=alpha_sweep` (each trained policy on clover's 20 test seeds
at the paper's flow; `make alpha-sweep`, `make alpha-sweep-shipped`) and the MPC's rows on the same
seeds (the main comparison's). A method is an (alpha, training protocol) pair; its runs are its
training seeds (`policy.seed`; `policy.protocol` is the `train` option the policy was trained
with), pooled the way the stress study pools them (analysis.stress): a stratified bootstrap over
runs and seeds, paired with the MPC on the seeds. time_succ and cte_succ are over successful
episodes (pooled over runs); CTE - MPC is the paired whole-episode mean |CTE|. An alpha of the
grid with no rows under any protocol is listed as missing. Fig. 5 is the trainings' paired
validation against the MPC alone (micropush.learn.validation), from their committed logs.
"""

from __future__ import annotations

import warnings
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402
import seaborn as sns  # noqa: E402

from analysis.collect import collect, read_published, steps_label  # noqa: E402
from analysis.render import ci_cells, validation_curves, write  # noqa: E402
from analysis.stats import N_BOOT, cube, keyed_rng, mean_diff, mean_stat, stratified_bootstrap  # noqa: E402
from analysis.study import Publish, Study  # noqa: E402

ALPHAS = (0.05, 0.15, 0.30)
TASKS = ("clover",)
# the paper's Tab. II (n = 20, clover): success, time (s), CTE (px), progress; for shape only,
# since its numbers come from its simulator, not ours
PAPER = {0.05: (0.10, 19.87, 0.951, 0.299), 0.15: (1.00, 19.36, 0.737, 1.000), 0.30: (0.85, 21.56, 0.698, 0.920)}
PROTOCOLS = {"sac": "paper (train=sac)", "fast": "train=fast"}


def runs(df: pd.DataFrame) -> pd.DataFrame:
    """ResRL-MPC's clover rows, each with its method (alpha, protocol) and run (training seed) as
    `contender`, the key analysis.stress's cubes stack on."""
    df = df[(df.controller == "resrl") & (df.curve == "clover")].copy()  # one block: the assigns below stay cheap
    if "policy.protocol" not in df:
        return df.iloc[:0]
    alpha = df["controller.alpha"].round(6)
    return df.assign(alpha=alpha, protocol=df["policy.protocol"].fillna("?"),
                     contender=[f"a{a:g}_{p}_s{int(s)}" for a, p, s in zip(alpha, df["policy.protocol"].fillna("?"),
                                                                          df["policy.seed"].fillna(-1))])


def nanmean_stat(x):
    """The mean over the episodes that have a value (the successes); nan in a resample with none."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        return np.nanmean(x, axis=(1, 2, 3))


def table(df: pd.DataFrame, base: pd.DataFrame) -> pd.DataFrame:
    base_success, base_cte = cube(base, "success", TASKS), cube(base, "cte_mean", TASKS)
    out = []
    for (alpha, protocol), rows in df.groupby(["alpha", "protocol"], sort=True):
        row = {"alpha": alpha, "protocol": protocol, "runs": rows.contender.nunique(), "steps": steps_label(rows),
               "n": len(rows), "status": "ok"}
        success, cte = cube(rows, "success", TASKS), cube(rows, "cte_mean", TASKS)
        if success is None:
            out.append({**row, "status": "incomplete"})
            continue
        rng = keyed_rng("alpha_sweep", float(alpha), protocol)
        row["success"], row["success_lo"], row["success_hi"] = stratified_bootstrap(mean_stat, [success], rng)
        row["gain"], row["gain_lo"], row["gain_hi"] = stratified_bootstrap(mean_diff, [success, base_success], rng)
        for name, col in (("time", "completion_time_s"), ("cte", "cte_succ")):
            values = cube(rows.assign(cte_succ=rows.cte_mean.where(rows.success.astype(bool))), col, TASKS, nan_ok=True)
            row[name], row[f"{name}_lo"], row[f"{name}_hi"] = stratified_bootstrap(nanmean_stat, [values], rng)
        row["cte_diff"], row["cte_diff_lo"], row["cte_diff_hi"] = stratified_bootstrap(mean_diff, [cte, base_cte], rng)
        row["progress"], row["progress_lo"], row["progress_hi"] = stratified_bootstrap(
            mean_stat, [cube(rows, "progress", TASKS)], rng)
        out.append(row)
    seen = {round(r["alpha"], 6) for r in out}
    out += [{"alpha": a, "protocol": "-", "status": "missing"} for a in ALPHAS if round(a, 6) not in seen]
    return pd.DataFrame(out).sort_values(["alpha", "protocol"], kind="stable").reset_index(drop=True)


def shown(t: pd.DataFrame) -> pd.DataFrame:
    def ci(name, digits=2, sign=False):
        return ci_cells(t, name, digits, sign, status=t.status)

    def paper(alpha):
        p = PAPER.get(round(float(alpha), 2))
        return "-" if p is None else f"{p[0]:.2f} / {p[1]:.2f} / {p[2]:.3f} / {p[3]:.3f}"

    return pd.DataFrame({
        "alpha": [f"{a:.2f}" for a in t.alpha],
        "protocol": [PROTOCOLS.get(p, p) for p in t.protocol],
        "runs": [int(r) if r == r else "-" for r in t.get("runs", pd.Series([np.nan] * len(t)))],
        "policy steps": t.get("steps", pd.Series(["-"] * len(t))).fillna("-"),
        "n": [int(n) if n == n else "-" for n in t.get("n", pd.Series([np.nan] * len(t)))],
        "success": ci("success"), "success - MPC": ci("gain", sign=True),
        "time_succ (s)": ci("time"), "CTE_succ (px)": ci("cte", 3), "CTE - MPC (px)": ci("cte_diff", 3, sign=True),
        "progress": ci("progress", 3),
        "paper: success / time / CTE / progress": [paper(a) for a in t.alpha],
    })


LEGEND = (f"ResRL-MPC on clover at the paper's flow, test seeds 0-19 per training run; runs: training seeds, pooled. "
          f"Mean [95% interval, stratified bootstrap over runs and seeds, {N_BOOT} resamples]. success - MPC and "
          "CTE - MPC: paired with the MPC alone on the same seeds (whole-episode mean |CTE|, px). time_succ (s) and "
          "CTE_succ (px): over successful episodes. protocol: the training's `train` option. paper: its Tab. II "
          "(its simulator, for shape only).")


def training_figure(root: Path, out: Path) -> None:
    """Fig. 5: the alpha trainings' paired validation (their logs under `root`, one folder each)."""
    logs = {}
    for d in sorted(root.glob("resrl_clover_a*")):
        log = d / "eval.csv"
        if log.exists() and "val_success_diff" in (rows := read_published(log)):
            logs[d.name.removeprefix("resrl_clover_")] = rows
    if not logs:
        return
    cells = read_published(next(d / "validation_reference.csv" for d in sorted(root.glob("resrl_clover_a*"))
                                if (d / "validation_reference.csv").exists()))
    validation_curves(logs, out, "alpha_training",
                      f"paired against the MPC alone on the same {len(cells)} episodes: "
                      f"{', '.join(sorted(cells.cell.unique()))} (curve_flow scale), seeds {cells.seed.min()}-"
                      f"{cells.seed.max()}; bands: 95% bootstrap intervals; a colour per alpha and protocol, a line "
                      "style per training seed", group=lambda label: label.rsplit("_s", 1)[0])


def draw(roots, base_root: Path, training: Path | None, tables: Path | None, figures: Path | None) -> pd.DataFrame:
    """The table into `tables` and, with `training` (the trainings' logs), Fig. 5 into `figures`
    (None: not drawn); returns the table. `base_root`: the main comparison's results (the MPC)."""
    sns.set_theme(style="whitegrid", context="paper")
    df = runs(collect(*roots))
    base = collect(base_root)
    base = base[(base.controller == "mpc") & (base.curve == "clover")].assign(contender="mpc")
    base = base[base.seed.isin(set(df.seed))] if len(df) else base
    t = table(df, base)
    if tables is not None:
        write(shown(t), tables / "alpha_sweep", LEGEND)
    if figures is not None and training is not None:
        training_figure(training, figures)
    return shown(t)


def _draw(results: Path, tables: Path | None, figures: Path | None) -> None:
    training = results / "training"
    draw([results / "alpha_sweep"], results / "main_table", training if training.exists() else None, tables, figures)


STUDIES = (
    Study("alpha_sweep", "the paper's alpha sweep: ResRL-MPC trained on clover per alpha, 20 seeds each",
          tables=lambda results, out: _draw(results, out, None), figures=lambda results, out: _draw(results, None, out),
          sweep="runs/alpha_sweep", publish=Publish(keep="controller.alpha,policy.protocol,policy.seed"),
          trainings=("training", "resrl_clover_a*"), needs=("main_table",)),
    Study("alpha_sweep_shipped", "the alpha sweep's alpha = 0.15 paper-protocol row from the shipped policy alone (20 seeds, no training)",
          sweep="runs/alpha_sweep_shipped", results="alpha_sweep",
          publish=Publish(keep="controller.alpha,policy.protocol,policy.seed")),
)
