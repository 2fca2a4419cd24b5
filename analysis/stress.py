"""Does the residual help where the MPC breaks? The stress study's table and figures.

    python -m analysis stress_eval tables|figures [--out DIR]   (from analysis/results)

From the episode rows of `experiment=stress_eval` (every contender on the flow axis, clover and
the unseen square and circle, 20 test seeds) and the trainings' eval.csv logs. Each method is a
contender with its training seeds pooled (stress_a030_s0, _s1, _s2 are one method, three runs; a
classical controller is one run). Per method, flow scale and curve group (clover; unseen =
square + circle), the interval estimates follow rliable (Agarwal et al., 2021): a stratified
bootstrap that resamples, within each task (curve), the method's runs and the 20 episode seeds
(the same seeds for the MPC in paired statistics). Reported: success, the paired success
difference from the MPC, the whole-episode mean CTE, and the probability of improvement over
the MPC, P(X > MPC): per task the share of (run, MPC) pairs whose success rate over the seeds is
higher (ties count half), averaged over the group's tasks. Each ablation (alpha 0.15, no contact
gate, the flow seen) is also read against the stress-trained alpha = 0.30 residual it changes one
thing of: their paired success difference, with both methods' training seeds resampled.
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import pandas as pd  # noqa: E402
import seaborn as sns  # noqa: E402

from analysis.collect import BASE, TUNED, collect, labelled, method_labels, method_of, read_published, steps_label  # noqa: E402
from analysis.render import band, ci_cells, facets, save, validation_curves, write  # noqa: E402
from analysis.stats import (  # noqa: E402
    GROUPS,
    N_BOOT,
    cells,
    cube,
    keyed_rng,
    mean_diff,
    mean_stat,
    prob_improvement,
    recovered_share,
    stratified_bootstrap,
)
from analysis.study import Publish, Study, run_module  # noqa: E402

TITLES = {"clover": "clover (the training curve)", "unseen": "unseen curves: square and circle"}
REF = "mpc_measured"  # what a residual's gain is measured against: the MPC that knows the flow
MAIN = "stress_a030"  # what each ablation changes one thing of: alpha 0.30, gated, 16 inputs
# read against MAIN too: the ablations and the cheaper training protocol of the same residual
ABLATIONS = ("stress_a015", "stress_a030_nogate", "stress_a030_flowobs", "stress_a030_fast", "stress_a015_fast",
             "stress_a030_nogate_fast", "stress_a030_flowobs_fast", "stress_a030_lean")
LEAN = {"stress_a030_lean": "stress_a030_fast"}  # train=lean against the same residual's train=fast
# the two figures: the baselines against the alpha = 0.30 residual under both protocols, and the
# ablations against that residual and the two MPCs (one panel of 14 methods cannot be read)
FIGURES = {
    "stress": ("pid", BASE, REF, TUNED, "resrl_nominal", MAIN, "stress_a030_fast"),
    "stress_ablations": (BASE, TUNED, MAIN, *(m for m in ABLATIONS if m != "stress_a030_fast")),
    # does a residual add to the MPC tuned for the conditions? and where the tuned PID stands
    "stress_tuned": ("pid", "pid_stress", BASE, TUNED, "stress_a030_fast", "stress_a030_tuned_lean",
                     "stress_a030_flowobs_fast", "stress_a030_flowobs_tuned_lean"),
}


def table(df: pd.DataFrame, labels: dict[str, str] | None = None) -> pd.DataFrame:
    """One row per method (of `labels`, by default conf/contender's, in their order), flow scale
    and curve group."""
    labels = method_labels() if labels is None else labels
    df = labelled(df, labels)
    out = []
    for method, scale, group, tasks, at in cells(df, labels):
        rows, base = at[at.method == method], at[at.method == BASE]
        row = {"method": method, "flow_scale": scale, "curves": group, "runs": rows.contender.nunique(),
               # a classical controller runs no policy: no training protocol
               "protocol": "-" if rows.get("controller.policy", pd.Series(dtype=object)).isna().all() else "train=" + "/".join(sorted(rows["train"].unique())),
               "steps": steps_label(rows), "n": len(rows)}
        success, cte = cube(rows, "success", tasks), cube(rows, "cte_mean", tasks)
        if success is None:
            continue  # a contender with missing jobs: not a complete cell
        rng = keyed_rng(method, float(scale), group)
        row["success"], row["success_lo"], row["success_hi"] = stratified_bootstrap(mean_stat, [success], rng)
        row["cte"], row["cte_lo"], row["cte_hi"] = stratified_bootstrap(mean_stat, [cte], rng)
        base_success = cube(base, "success", tasks)
        if method != BASE and base_success is not None:
            row["d_success"], row["d_success_lo"], row["d_success_hi"] = stratified_bootstrap(
                mean_diff, [success, base_success], rng)
            row["p_improve"], row["p_improve_lo"], row["p_improve_hi"] = stratified_bootstrap(
                prob_improvement, [success, base_success], rng)
        out.append(row)
    t = pd.DataFrame(out)
    # the share of the flow-aware MPC's gain, where that gain is itself clear (its interval above 0)
    if "d_success_lo" not in t:
        return t
    clear = {(r.flow_scale, r.curves) for r in t.itertuples() if r.method == REF and r.d_success_lo > 0}
    for i, r in t.iterrows():
        if r.method in (BASE, REF) or (r.flow_scale, r.curves) not in clear:
            continue
        tasks = GROUPS[r.curves]
        at = df[(df["flow.scale"] == r.flow_scale) & df.curve.isin(tasks)]
        cubes = [cube(at[at.method == m], "success", tasks) for m in (r.method, BASE, REF)]
        t.loc[i, ["recovered", "recovered_lo", "recovered_hi"]] = stratified_bootstrap(
            recovered_share, cubes, keyed_rng("recovered", r.method, float(r.flow_scale), r.curves))
    # what each ablation changes: its success against the stress-trained alpha = 0.30 residual's
    paired_against(t, df, t.method.isin(ABLATIONS), MAIN, "d_main", "ablation")
    # is the cheapest protocol as good as train=fast, of which it is the first 2e5 steps?
    for lean, fast in LEAN.items():
        if fast in set(df.method):
            paired_against(t, df, t.method == lean, fast, "d_fast", "lean")
    # does a residual still gain over an MPC tuned for the conditions it was trained under?
    if TUNED in set(df.method):
        paired_against(t, df, ~t.method.isin((BASE, TUNED)), TUNED, "d_tuned", "tuned")
    return t


def paired_against(t: pd.DataFrame, df: pd.DataFrame, which: pd.Series, ref: str, col: str, key: str) -> None:
    """For the rows `which` of `t`: the method's success minus `ref`'s, paired on the seeds, both
    methods' training seeds resampled, into t[col], t[col_lo], t[col_hi] (where `ref` has the cell)."""
    for i, r in t[which].iterrows():
        tasks = GROUPS[r.curves]
        at = df[(df["flow.scale"] == r.flow_scale) & df.curve.isin(tasks)]
        cubes = [cube(at[at.method == m], "success", tasks) for m in (r.method, ref)]
        if cubes[1] is not None:
            t.loc[i, [col, f"{col}_lo", f"{col}_hi"]] = stratified_bootstrap(
                mean_diff, cubes, keyed_rng(key, r.method, float(r.flow_scale), r.curves))


def shown(t: pd.DataFrame, labels: dict[str, str] | None = None) -> pd.DataFrame:
    def ci(name, digits=2, sign=False):
        return ci_cells(t, name, digits, sign)

    columns = {
        "method": t.method.map(method_labels() if labels is None else labels), "runs": t.runs, "protocol": t.protocol, "policy steps": t.steps,
        "flow scale": [f"{v:g}" for v in t.flow_scale], "curves": t.curves, "n": t.n,
        "success": ci("success"), "success - MPC": ci("d_success", sign=True),
        "P(better than MPC)": ci("p_improve"), "share of flow-aware gain": ci("recovered", sign=True),
        "success - stress a=0.30": ci("d_main", sign=True),
    }
    if "d_tuned" in t:  # where the stress-tuned MPC has rows
        columns["success - tuned MPC"] = ci("d_tuned", sign=True)
    if "d_fast" in t:  # where a train=lean residual has its train=fast twin
        columns["success - train=fast"] = ci("d_fast", sign=True)
    return pd.DataFrame({**columns, "CTE (px)": ci("cte", 3)})


LEGEND = (f"Per method, flow scale (x the paper's flow bounds and noise; 1 = the paper's flow) and curves (clover: the "
          "training curve; unseen: square and circle), 20 test seeds per curve and run. runs: the training seeds pooled "
          "(a classical controller is one run). Mean [95% interval, stratified bootstrap over runs and seeds within each "
          f"curve, {N_BOOT} resamples]. success - MPC: paired on the same seeds. P(better than MPC): rliable's probability "
          "of improvement on the per-run success rates (ties count half), averaged over the curves. share of flow-aware "
          "gain: (success - MPC) / (flow-aware MPC - MPC), on the same resamples, shown where the flow-aware MPC's gain "
          "has its interval above 0 (1 = a residual that does as well as knowing the flow). success - stress a=0.30: "
          "an ablation's (alpha 0.15, no contact gate, sees the flow) or the cheaper protocol's paired success difference "
          "from the stress-trained alpha = 0.30 residual of the paper protocol, both methods' training seeds resampled. "
          "success - train=fast: the train=lean residual's paired success difference from the same residual trained with "
          "train=fast, both methods' training seeds resampled. "
          "protocol: the SAC protocol of the training (train=sac: the paper's; train=fast: 1 update every 4 steps; train=lean: "
          "train=fast stopped at 2e5 steps). "
          "CTE: whole-episode "
          "mean |CTE|, every episode. policy steps: training steps of each run's policy (\"of 500k\": exported at a "
          "checkpoint of an unfinished training).")


def figure(t: pd.DataFrame, df: pd.DataFrame, out: Path, name: str, labels: dict[str, str]) -> None:
    """Figure `name` of FIGURES: success and mean CTE against the flow scale, its methods only;
    each method's colour follows its place in `labels` (conf/contender's order)."""
    methods = [m for m in FIGURES[name] if m in set(t.method)]
    # tab10's ten colours, then Dark2's, so that no two methods share one: Dark2's green and gold
    # first, its slate and magenta (near tab10's purple and pink) next, its orange (near the MPC's)
    # last. The stress-tuned MPC is black, so that adding it kept the others' colours.
    dark2 = [sns.color_palette("Dark2")[i] for i in (0, 4, 5, 2, 3, 6, 7, 1)]
    palette = dict(zip([m for m in labels if m != TUNED], sns.color_palette("tab10") + dark2))
    palette[TUNED] = (0.1, 0.1, 0.1)
    fig, grid = facets(2, len(GROUPS), (5.2, 3.2), sharex=True)
    per_run = (df.assign(method=df.contender.map(method_of))
               .groupby(["method", "contender", "flow.scale", "curve"], as_index=False)[["success", "cte_mean"]].mean())
    for j, (group, tasks) in enumerate(GROUPS.items()):
        for i, (col, ylabel) in enumerate((("success", "success rate"), ("cte", "mean |CTE| (px)"))):
            ax = grid[i, j]
            for m in methods:
                c = t[(t.method == m) & (t.curves == group)].sort_values("flow_scale")
                partial = next((steps for steps in c.steps if " of " in steps), None)
                label = labels[m] + (f" [policies at {partial}]" if partial else "")
                band(ax, c.flow_scale, c[col], c[f"{col}_lo"], c[f"{col}_hi"], palette[m], label, lw=1.4, alpha=0.12)
                runs = per_run[(per_run.method == m) & per_run.curve.isin(tasks)]
                if runs.contender.nunique() > 1:  # the training seeds, one thin line each
                    for _, r in runs.groupby("contender"):
                        r = r.groupby("flow.scale")[["success", "cte_mean"]].mean()
                        ax.plot(r.index, r["success" if col == "success" else "cte_mean"], lw=0.6, ls="--",
                                color=palette[m], alpha=0.8)
            if i == 0:
                ax.set_title(TITLES[group], fontsize=9)
                ax.set_ylim(-0.05, 1.05)
            else:
                ax.set_xlabel("flow scale (x the paper's bounds and noise)")
            if j == 0:
                ax.set_ylabel(ylabel)
    # the legend below the panels, where it hides no line; three entries a row
    handles, names = grid[0, 0].get_legend_handles_labels()
    rows = -(-len(names) // 3)
    fig.legend(handles, names, loc="lower center", ncol=min(len(names), 3), fontsize=7, frameon=False,
               bbox_to_anchor=(0.5, 0.025))
    fig.text(0.5, 0.005, "bands: 95% stratified-bootstrap intervals; dashed: each training seed", ha="center", fontsize=7)
    fig.tight_layout(rect=(0, 0.03 + 0.03 * rows, 1, 1))
    save(fig, out, name)


def training_figure(root: Path, out: Path) -> None:
    logs = [(d.name, read_published(d / "eval.csv")) for d in sorted(root.glob("stress_*")) if (d / "eval.csv").exists()]
    # two kinds of log: the paired validation's (val_success_diff; train=fast and lean) and the paper
    # protocol's six trainings, validated unpaired against eval_reference.csv (their own figure)
    paired = {name.removeprefix("stress_"): log for name, log in logs if "val_success_diff" in log}
    if paired:
        cells = read_published(next(root.glob("stress_*/validation_reference.csv")))
        validation_curves(paired, out, "stress_validation",
                          f"paired against the MPC alone on the same {len(cells)} episodes: "
                          f"{', '.join(sorted(cells.cell.unique()))} (curve_flow scale), seeds {cells.seed.min()}-"
                          f"{cells.seed.max()}; bands: 95% bootstrap intervals; a colour per method, a line style per "
                          "training seed", group=method_of)
    logs = [(name, log) for name, log in logs if "eval_success" in log]
    if not logs:
        return
    fig, axes = plt.subplots(1, 3, figsize=(13, 3.4))
    colours = dict(zip([name for name, _ in logs], sns.color_palette("tab10", n_colors=len(logs))))
    for name, log in logs:
        for ax, col in zip(axes, ("eval_success", "eval_return", "eval_cte")):
            # markers too: a training with a single logged row is a point, which a bare line hides
            ax.plot(log.step / 1000, log[col], lw=1.1, marker="o", ms=2, color=colours[name], label=name.removeprefix("stress_"))
    refs = [read_published(d / "eval_reference.csv") for d in sorted(root.glob("stress_*")) if (d / "eval_reference.csv").exists()]
    if refs:  # the trainings share their validation task, so their references are one level
        ref = pd.concat(refs).drop_duplicates(subset=["eval_success", "eval_return", "eval_cte"])
        for ax, col in zip(axes, ("eval_success", "eval_return", "eval_cte")):
            for i, v in enumerate(ref[col]):
                ax.axhline(v, color="0.3", lw=1.0, ls=":", label="MPC alone (zero residual)" if i == 0 else None)
    for ax, label in zip(axes, ("validation success (10 episodes)", "validation return", "validation mean |CTE| (px)")):
        ax.set_title(label, fontsize=9)
        ax.set_xlabel("training steps (thousands)")
    axes[0].set_ylim(-0.05, 1.05)
    axes[0].legend(fontsize=7)
    fig.text(0.5, 0.005, "validation seeds 1000-1009 under the training randomisation (flow scale ~ U[1, 2.5])",
             ha="center", fontsize=7)
    fig.tight_layout(rect=(0, 0.03, 1, 1))
    save(fig, out, "stress_training")


def draw(roots, training: Path | None, tables: Path | None, figures: Path | None) -> pd.DataFrame:
    """The table into `tables`, the figures (and, with `training`, the trainings' validation
    figures) into `figures` (None: not drawn); returns the table."""
    sns.set_theme(style="whitegrid", context="paper")
    df, labels = collect(*roots), method_labels()
    t = table(df, labels)
    if tables is not None:
        tuned = (" success - tuned MPC: the paired success difference from the nominal MPC with its own parameters "
                 "tuned under the stress training's randomisation (experiment=mpc_tuning, conf/controller/mpc_stress.yaml)."
                 if "d_tuned" in t else "")
        if any("_tuned" in m for m in t.method):
            tuned += (" \"on the tuned MPC\": the residual corrects mpc_stress (controller/nominal=mpc_stress), not the "
                      "paper-flow MPC.")
        write(shown(t, labels), tables / "stress", LEGEND + tuned)
    if figures is not None:
        for name in FIGURES:
            figure(t, df, figures, name, labels)
        if training is not None:
            training_figure(training, figures)
    return shown(t, labels)


def ship_contenders() -> int:
    """After the stress trainings: each finished one into the package under its one name, where its
    contender runs it (micropush.ship_policy --contender). One still unfinished is named in one line
    and keeps the copy shipped before; that is no failure of the study (a rerun resumes it)."""
    if run_module("micropush.ship_policy", "--contender") != 0:
        print("not every stress training has finished: those keep the policy shipped before")
    return 0


STUDIES = (
    Study("stress_training", "the stress-trained ResRL-MPC runs of conf/variant, then each finished one shipped",
          experiment="stress_training", after=ship_contenders, trainings=("stress_training", "stress_*")),
    Study("stress_eval", "every contender on the flow axis x clover, square, circle x 20 seeds",
          tables=lambda results, out: draw([results / "stress_eval"], results / "stress_training", out, None),
          figures=lambda results, out: draw([results / "stress_eval"], results / "stress_training", None, out),
          sweep="runs/stress_eval", publish=Publish(format="parquet", keep="contender"),
          blas_pin=True, failed_jobs_ok=True, needs=("stress_training",)),
)
