"""How many training steps does a residual need? The learning-curve study's table and figure.

    python -m analysis learning_curve tables|figures [--out DIR]   (from analysis/results)

From the episode rows of `experiment=learning_curve` (each validation snapshot of the trainings
on the stress study's test cells: flow scale 1.5 and 2 x clover, square, circle x test seeds
0-19) and the MPC's rows on the same cells and seeds (the stress study's). A snapshot's training
is the directory its policy came from (runs/train/<training>/snapshots/step_<steps>.pt); the
trainings of one method (their names without the _s<seed> suffix) are its runs. Per method and
training steps, the paired success difference from the MPC, pooled over the six (curve, flow
scale) tasks with equal weight: a stratified bootstrap over runs and seeds within each task
(analysis.stress). "Steps to the final gain": the first snapshot from which every later one's
gain lies inside the final snapshot's 95% interval.
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import pandas as pd  # noqa: E402
import seaborn as sns  # noqa: E402

from analysis.collect import BASE, TUNED, collect, method_of  # noqa: E402
from analysis.render import band, ci_cells, save, write  # noqa: E402
from analysis.stats import GROUPS, N_BOOT, cube, keyed_rng, mean_diff, mean_stat, stratified_bootstrap  # noqa: E402
from analysis.study import Publish, Study  # noqa: E402

SCALES = (1.5, 2.0)


def nominal_of(method: str) -> str:
    """The MPC a method's residual corrects, whose rows its gain is read against: the stress-tuned
    MPC for a residual trained on it (controller/nominal=mpc_stress), else the paper-flow MPC."""
    return TUNED if "_tuned" in method else BASE


def with_tasks(df: pd.DataFrame) -> pd.DataFrame:
    """Rows of the learning-curve cells, each (curve, flow scale) one task: `curve` becomes
    curve@scale, the key analysis.stress's cubes stratify on."""
    df = df[df["flow.scale"].isin(SCALES)]
    return df.assign(curve=df.curve + "@" + df["flow.scale"].map(lambda s: f"{s:g}"))


def snapshots(df: pd.DataFrame) -> pd.DataFrame:
    """The snapshot rows with their training (as `contender`), method and steps."""
    training = df["controller.policy"].map(lambda p: Path(p).parts[-3])
    return with_tasks(df.assign(contender=training, method=training.map(method_of), steps=df["policy.steps"].astype(int)))


def table(snaps: pd.DataFrame, bases: dict[str, pd.DataFrame]) -> pd.DataFrame:
    """`bases`: the rows of each nominal MPC (nominal_of) on the same cells and seeds."""
    tasks = tuple(sorted(snaps.curve.unique()))
    out = []
    for (method, steps), rows in snaps.groupby(["method", "steps"], sort=True):
        base_success = cube(bases[nominal_of(method)], "success", tasks)
        success = cube(rows, "success", tasks)
        if success is None or base_success is None:
            continue  # a snapshot with missing jobs: not a complete point
        rng = keyed_rng("learning_curve", method, int(steps))
        row = {"method": method, "nominal": nominal_of(method), "steps": int(steps), "runs": rows.contender.nunique(),
               "n": len(rows)}
        row["success"], row["success_lo"], row["success_hi"] = stratified_bootstrap(mean_stat, [success], rng)
        row["gain"], row["gain_lo"], row["gain_hi"] = stratified_bootstrap(mean_diff, [success, base_success], rng)
        out.append(row)
    t = pd.DataFrame(out)
    for method, rows in t.groupby("method"):
        final = rows.iloc[-1]
        inside = (rows.gain >= final.gain_lo) & (rows.gain <= final.gain_hi)
        # the first step from which every later snapshot is inside the final interval
        reached = rows.steps[inside[::-1].cummin()[::-1]].min()
        t.loc[rows.index, "reached"] = [s == reached for s in rows.steps]
    return t


LEAN_STEPS, FAST_STEPS = 200_000, 500_000  # train=lean stops train=fast at 2e5 of its 5e5 steps


def lean_vs_fast(snaps: pd.DataFrame) -> pd.DataFrame:
    """train=lean is train=fast stopped at 2e5 steps (the same updates, validations and
    checkpoints up to there), so a train=fast training's 200k-step snapshot is the train=lean
    policy of its seed. Per method with both snapshots, per stress cell (clover, unseen x flow
    scale 1.5, 2): success at 200k, at 500k, and their paired difference, the runs resampled."""
    out = []
    for method, m in snaps.groupby("method", sort=True):
        if not {LEAN_STEPS, FAST_STEPS} <= set(m.steps):
            continue
        for scale in SCALES:
            for group, curves in GROUPS.items():
                tasks = tuple(f"{c}@{scale:g}" for c in curves)
                lean, fast = (cube(m[m.steps == steps], "success", tasks) for steps in (LEAN_STEPS, FAST_STEPS))
                if lean is None or fast is None:
                    continue
                rng = keyed_rng("lean_vs_fast", method, float(scale), group)
                row = {"method": method, "flow_scale": scale, "curves": group, "runs": lean.shape[0], "n": lean.size}
                row["lean"], row["lean_lo"], row["lean_hi"] = stratified_bootstrap(mean_stat, [lean], rng)
                row["fast"], row["fast_lo"], row["fast_hi"] = stratified_bootstrap(mean_stat, [fast], rng)
                row["diff"], row["diff_lo"], row["diff_hi"] = stratified_bootstrap(mean_diff, [lean, fast], rng)
                out.append(row)
    return pd.DataFrame(out)


def shown_lean(t: pd.DataFrame) -> pd.DataFrame:
    def ci(name, sign=False):
        return ci_cells(t, name, 2, sign)

    return pd.DataFrame({"method": t.method, "flow scale": [f"{v:g}" for v in t.flow_scale], "curves": t.curves,
                         "runs": t.runs, "n": t.n, "train=lean (200k)": ci("lean"), "train=fast (500k)": ci("fast"),
                         "lean - fast": ci("diff", sign=True)})


LEAN_LEGEND = (f"train=lean against train=fast on the four stress cells (clover; unseen: square and circle; at 1.5x and "
               "2x the paper's flow), test seeds 0-19. train=lean is train=fast stopped at 2e5 steps, so each training's "
               "200k-step snapshot is the train=lean policy of its seed. Mean [95% interval, stratified bootstrap over "
               f"runs and seeds within each curve, {N_BOOT} resamples]; lean - fast paired on the seeds.")


def shown(t: pd.DataFrame) -> pd.DataFrame:
    def ci(name, sign=False):
        return ci_cells(t, name, 2, sign)

    columns = {"method": t.method, "training steps": [f"{s // 1000}k" for s in t.steps], "runs": t.runs,
               "n": t.n, "success": ci("success")}
    if (t.nominal != BASE).any():  # a residual on the tuned MPC: its gain is over that MPC
        columns["nominal MPC"] = t.nominal
        columns["success - nominal MPC"] = ci("gain", sign=True)
    else:
        columns["success - MPC"] = ci("gain", sign=True)
    return pd.DataFrame({**columns,
                         "final gain reached": ["from here" if r else "" for r in t.reached]})


LEGEND = (f"Each training's validation snapshots on flow scale 1.5 and 2 x clover, square, circle x test seeds 0-19 "
          f"(n episodes per row), the runs (training seeds) pooled. Mean [95% interval, stratified bootstrap over runs "
          f"and seeds within each of the six curve x flow-scale tasks, {N_BOOT} resamples], the tasks weighted equally. "
          "success - MPC: paired on the same seeds and cells (where a residual corrects the stress-tuned MPC, "
          "controller/nominal=mpc_stress, its gain is over that MPC: success - nominal MPC). final gain reached: the "
          "first snapshot from which every later snapshot's gain lies inside the final snapshot's interval.")


def figure(t: pd.DataFrame, base_level: float, out: Path) -> None:
    fig, ax = plt.subplots(figsize=(5.6, 3.4))
    colours = dict(zip(sorted(t.method.unique()), sns.color_palette("tab10")))
    for method, rows in t.groupby("method"):
        band(ax, rows.steps / 1000, rows.gain, rows.gain_lo, rows.gain_hi, colours[method], method, lw=None)
    ax.axhline(0.0, color="0.3", lw=1.0, ls=":", label=f"the nominal MPC alone (the paper-flow MPC's success {base_level:.2f})")
    ax.set_xlabel("training steps (thousands)")
    ax.set_ylabel("success - nominal MPC (paired)")
    ax.set_title("test seeds at 1.5x and 2x the flow, clover + square + circle", fontsize=9)
    ax.legend(fontsize=7, loc="upper left")
    fig.tight_layout()
    save(fig, out, "learning_curve")


def draw(roots, base_root: Path, tables: Path | None, figures: Path | None) -> pd.DataFrame:
    """The table into `tables` and the figure into `figures` (None: not drawn); returns the table.
    `base_root`: the stress study's results, whose MPC rows are the baseline."""
    sns.set_theme(style="whitegrid", context="paper")
    snaps = snapshots(collect(*roots))
    rows = collect(base_root)
    bases = {}
    for nominal in (BASE, TUNED):
        base = with_tasks(rows[rows.contender == nominal])
        bases[nominal] = base[base.curve.isin(set(snaps.curve)) & base.seed.isin(set(snaps.seed))]
    base = bases[BASE]
    t = table(snaps, bases)
    if tables is not None:
        write(shown(t), tables / "learning_curve", LEGEND)
        lean = lean_vs_fast(snaps)
        if not lean.empty:
            write(shown_lean(lean), tables / "lean_vs_fast", LEAN_LEGEND)
    if figures is not None:
        figure(t, float(base.success.mean()), figures)
    return shown(t)


STUDIES = (
    Study("learning_curve", "each training's validation snapshots on the stress test cells",
          tables=lambda results, out: draw([results / "learning_curve"], results / "stress_eval", out, None),
          figures=lambda results, out: draw([results / "learning_curve"], results / "stress_eval", None, out),
          sweep="runs/learning_curve", publish=Publish(format="parquet", keep="controller.policy"), blas_pin=True,
          needs=("stress_eval",)),
)
