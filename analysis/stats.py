"""The statistics engine of every study: each estimate has one name and one definition here.

- `bootstrap_ci`: the plain percentile bootstrap of a mean over seeds (one run).
- `paired_bootstrap_ci`: the same for a paired difference on the seeds two controllers share.
- `p_mean_better`: over paired-seed resamples, the share in which a method's mean beats a
  baseline's (the main comparison's p columns).
- `stratified_bootstrap` over `cube`s (runs x tasks x seeds): rliable's interval estimate for
  several training runs, paired on the shared seeds; its statistics `mean_stat`, `mean_diff`
  (paired difference), `recovered_share` (share of a reference's gain) and `prob_improvement`
  (rliable's P(X > Y) over runs).
- `keyed_rng`: each cell's bootstrap stream, named by what it is for.
- `comparison`: the per-curve comparison of controllers (the main table's, the held-out curves'):
  each metric's interval per cell and, against a method, `p_mean_better`.
- `cells`: the stress studies' test grid (flow scale x curve group) of each method.

Intervals are 95% percentile intervals over N_BOOT resamples.
"""

from __future__ import annotations

import warnings
from collections.abc import Iterator

import numpy as np
import pandas as pd

# the percentile bootstrap of a mean and the keyed streams live in micropush.stats, where a
# training's validation uses them too; here they are the analysis's own names for the same thing
from micropush.stats import N_BOOT, bootstrap_ci, keyed_rng, percentile_interval  # noqa: F401


def cell_rng(seed: int, cell: pd.DataFrame) -> np.random.Generator:
    """The bootstrap stream of one cell, from the seed and what the cell is (curve, controller and,
    where it has one, alpha): a cell's intervals do not move when other cells come, go or reorder,
    and the same episodes get the same intervals in every table."""
    alphas = cell["controller.alpha"].dropna().unique() if "controller.alpha" in cell else []
    key = (str(cell.curve.iloc[0]), str(cell.controller.iloc[0]), round(float(alphas[0]), 6) if len(alphas) == 1 else None)
    return keyed_rng(*key, seed=seed)


def paired_bootstrap_ci(cell: pd.DataFrame, base: pd.DataFrame, col: str, rng: np.random.Generator) -> tuple[float, float, float]:
    """Mean and 95% percentile-bootstrap interval of cell - base over the (curve, seed) episodes
    both ran: the paired difference on shared seeds, one run each."""
    a = cell.set_index(["curve", "seed"])[col]
    b = base.set_index(["curve", "seed"])[col]
    both = a.index.intersection(b.index)
    return bootstrap_ci((a.loc[both] - b.loc[both]).to_numpy(dtype=float), rng)


def p_mean_better(method: pd.DataFrame, base: pd.DataFrame, col: str, higher_is_better: bool,
                  rng: np.random.Generator, n_boot: int = N_BOOT) -> float:
    """P(method's mean beats the baseline's) over bootstrap resamples of the seeds both ran (ties
    half): how sure the paired seeds make us of the sign of a difference in means. Not rliable's
    probability of improvement, which compares runs (`prob_improvement`). Hand-written: scipy's
    bootstrap gives intervals, not this share of resamples."""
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


def cube(rows: pd.DataFrame, col: str, tasks: tuple[str, ...], nan_ok: bool = False) -> np.ndarray | None:
    """`col` as an array (runs, tasks, seeds); None unless every (run, task) has the same seeds.
    `nan_ok`: an episode's NaN (a failure's completion time) stays NaN in the cube, and only a
    missing episode makes it None."""
    if nan_ok and cube(rows.assign(present=1.0), "present", tasks) is None:
        return None
    runs = sorted(rows.contender.unique())
    seeds = sorted(rows.seed.unique())
    table = rows.pivot_table(index=["contender", "curve"], columns="seed", values=col, aggfunc="first", dropna=False)
    full = pd.MultiIndex.from_product([runs, tasks], names=["contender", "curve"])
    table = table.reindex(index=full, columns=seeds)
    if not nan_ok and table.isna().to_numpy().any():
        return None
    return table.to_numpy(dtype=float).reshape(len(runs), len(tasks), len(seeds))


def stratified_bootstrap(stat, cubes: list[np.ndarray], rng: np.random.Generator, n_boot: int = N_BOOT):
    """stat(*cubes) and its 95% percentile interval, resampling within each task every cube's runs
    (each from its own) and the seeds, which all cubes share (the pairing). rliable's stratified
    bootstrap (Agarwal et al., 2021) resamples runs within tasks; it has no shared-seed pairing
    across methods, which the paired statistics here need, so this one is hand-written."""
    n_runs, n_tasks, n_seeds = cubes[0].shape
    runs = rng.integers(0, n_runs, size=(n_boot, n_tasks, n_runs))
    seeds = rng.integers(0, n_seeds, size=(n_boot, n_tasks, n_seeds))
    # drawn after the seeds and only for a cube of several runs: a one-run baseline (a classical
    # controller) draws nothing, so the comparisons with it keep their random stream
    others = [np.zeros((n_boot, n_tasks, 1), dtype=int) if c.shape[0] == 1 else
              rng.integers(0, c.shape[0], size=(n_boot, n_tasks, c.shape[0])) for c in cubes[1:]]
    t = np.arange(n_tasks)[None, :, None, None]
    s = seeds[:, :, None, :]

    def take(c, r):
        return c[r[..., None], t, s]  # (n_boot, tasks, runs, seeds)

    boots = [take(cubes[0], runs)] + [take(c, r) for c, r in zip(cubes[1:], others)]
    values = stat(*boots)
    point = stat(*[c.transpose(1, 0, 2)[None] for c in cubes])  # the data itself, as (1, tasks, runs, seeds)
    # nan-aware: a ratio is undefined in the rare resample whose denominator is not positive
    # (and in all of them where there is nothing to divide by: the interval is then nan too)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        lo, hi = percentile_interval(values)
    return float(point[0]), lo, hi


def mean_stat(x):
    return x.mean(axis=(1, 2, 3))


def mean_diff(x, base):
    return x.mean(axis=(1, 2, 3)) - base.mean(axis=(1, 2, 3))


def recovered_share(x, base, ref):
    """(x - base) / (ref - base) in success: the share of the reference's gain over the baseline
    that x recovers (nan where the reference gains nothing in a resample)."""
    gain = ref.mean(axis=(1, 2, 3)) - base.mean(axis=(1, 2, 3))
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(gain > 0, mean_diff(x, base) / gain, np.nan)


def prob_improvement(x, base):
    """Per task, P(run score > the baseline's score) with ties half, averaged over tasks."""
    xs, bs = x.mean(axis=3), base.mean(axis=3)[:, :, :1]  # (n, tasks, runs), (n, tasks, 1)
    p = (xs > bs).astype(float) + 0.5 * (xs == bs)
    return p.mean(axis=(1, 2))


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


GROUPS = {"clover": ("clover",), "unseen": ("square", "circle")}  # the stress studies' curve groups


def cells(df: pd.DataFrame, methods) -> Iterator[tuple[str, float, str, tuple[str, ...], pd.DataFrame]]:
    """(method, flow scale, curve group, its curves, every method's rows there) for each method of
    `methods` present in `df`, in the table's order; `df` has a `method` column."""
    for method in [m for m in methods if m in set(df.method)]:
        for scale in sorted(df["flow.scale"].unique()):
            for group, tasks in GROUPS.items():
                yield method, scale, group, tasks, df[(df["flow.scale"] == scale) & df.curve.isin(tasks)]
