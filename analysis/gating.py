"""Where does a residual act? The contact gate's study, read from per-step traces.

    python -m micropush.run experiment=gating                 (48 jobs with traces; about 6 min)
    python -m analysis.publish gating runs/gating --trace-seeds '' --phases
    python -m analysis gating tables [--out DIR]   (from analysis/results)

The nominal MPC is in one of three phases at each step (`approach`: moving to the push point
behind the cell; `around`: going round the cell to get back behind it; `push`: in contact). Per
episode, `phase_columns` counts the steps of each phase, the entries into `around` (each a push side
lost, however briefly: the MPC switches back to going round) and the mean
residual magnitude |u - u_nom| in each phase (px/s; u the applied command after the envelope,
u_nom the MPC's), and in `push` the flow's mean drag on the cell |c_c u_f(p_c)| (px/s, what the
push must cancel), the residual's mean component against that drag (px/s), the share of steps
whose residual action is at its bound on an axis (|a| >= 0.99, a residual of alpha * v_max there)
and the share whose command u_nom + alpha v_max a the speed envelope clips (|.| > v_max). A
contact-gated residual is zero outside `push` by construction (checked in the tests); the
ablation without the gate may act everywhere. Per method, flow scale and curve group the table gives success and the around-entries per episode with the stress study's
stratified-bootstrap intervals (training seeds pooled), the mean length of a spell going round,
the share of steps in each phase and the step-weighted mean residual in each.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from analysis.collect import collect, labelled, method_labels
from analysis.render import ci_cells, write
from analysis.stats import N_BOOT, cells, cube, keyed_rng, mean_stat, stratified_bootstrap
from analysis.study import Publish, Study

PHASES = ("approach", "around", "push")
AT_BOUND = 0.99  # |action| on an axis from which the residual counts as at its bound alpha * v_max


def phase_columns(trace: pd.DataFrame, residual_bound: float = 0.0, v_max: float = np.inf) -> pd.DataFrame:
    """One row per episode seed of a trace: steps_<phase>, residual_<phase> (mean |u - u_nom|,
    px/s; NaN where the episode never was in that phase), around_entries, and over the push steps
    drift_push (mean |cell drift|, px/s), against_push (mean component of u - u_nom against the
    drift, px/s), bound_push (share with the action at its bound) and clipped_push (share whose
    command u_nom + residual_bound * action exceeds v_max, px/s, and is clipped by the envelope)."""
    unknown = set(trace.phase.unique()) - set(PHASES)
    if unknown:
        raise ValueError(f"phase={sorted(unknown)[0]!r} is not one the MPC reports: expected one of {PHASES} "
                         "(a controller without the MPC's phases, e.g. the PID, has no phase to read)")
    trace = trace.sort_values(["seed", "step"], kind="stable")
    du_x, du_y = trace.u_x - trace.u_nom_x, trace.u_y - trace.u_nom_y
    drift = np.hypot(trace.cell_drift_x, trace.cell_drift_y)
    command = np.hypot(trace.u_nom_x + residual_bound * trace.action_x, trace.u_nom_y + residual_bound * trace.action_y)
    by = trace.assign(
        residual=np.hypot(du_x, du_y), drift=drift,
        against=-(du_x * trace.cell_drift_x + du_y * trace.cell_drift_y) / np.maximum(drift, 1e-12),
        bound=np.maximum(trace.action_x.abs(), trace.action_y.abs()) >= AT_BOUND,
        clipped=command > v_max,
    ).groupby(["seed", "phase"])
    steps = by.size().unstack(fill_value=0).reindex(columns=PHASES, fill_value=0)
    mean = by.residual.mean().unstack().reindex(columns=PHASES)
    previous = trace.groupby("seed").phase.shift()
    # an episode that starts going round has lost nothing: only a switch from another phase counts
    entered = (trace.phase == "around") & previous.notna() & (previous != "around")
    out = pd.DataFrame({f"steps_{p}": steps[p] for p in PHASES} | {f"residual_{p}": mean[p] for p in PHASES})
    out["around_entries"] = entered.groupby(trace.seed).sum().reindex(out.index).astype(int)
    for name in ("drift", "against", "bound", "clipped"):
        out[f"{name}_push"] = by[name].mean().unstack().reindex(columns=PHASES)["push"].astype(float)
    return out.rename_axis("seed").reset_index()


def with_phases(episodes: pd.DataFrame, run_dir: Path) -> pd.DataFrame:
    """A run's episode rows with the phase columns of its trace.parquet joined on the seed."""
    trace = pd.read_parquet(run_dir / "trace.parquet", columns=["seed", "step", "phase", "u_x", "u_y", "u_nom_x", "u_nom_y",
                                                             "cell_drift_x", "cell_drift_y", "action_x", "action_y"])
    # one controller per run: its residual's bound alpha * v_max (none for the MPC) and the envelope
    v_max = float(episodes["simulator.v_max"].iloc[0])
    alpha = episodes["controller.alpha"].iloc[0] if "controller.alpha" in episodes else np.nan
    bound = 0.0 if pd.isna(alpha) else float(alpha) * v_max
    merged = episodes.merge(phase_columns(trace, bound, v_max), on="seed", how="left", validate="one_to_one")
    if merged.steps_push.isna().any():
        raise ValueError(f"{run_dir}/trace.parquet has no steps for seeds {sorted(merged.seed[merged.steps_push.isna()])}")
    return merged


def weighted(values: pd.Series, weights: pd.Series) -> float:
    """The mean of per-episode means weighted by their steps: the mean over every step (NaN if none)."""
    return (values.fillna(0.0) * weights).sum() / weights.sum() if weights.sum() else np.nan


def table(df: pd.DataFrame, labels: dict[str, str] | None = None) -> pd.DataFrame:
    """One row per method (named and ordered as conf/contender's, or `labels`), flow scale and
    curve group."""
    labels = method_labels() if labels is None else labels
    df = labelled(df, labels)
    out = []
    for method, scale, group, tasks, at in cells(df, labels):
        rows = at[at.method == method]
        success, entries = cube(rows, "success", tasks), cube(rows, "around_entries", tasks)
        if rows.empty or success is None:
            continue  # a cell this run did not cover, or covered only in part
        rng = keyed_rng("gating", method, float(scale), group)
        row = {"method": method, "flow_scale": scale, "curves": group, "runs": rows.contender.nunique(), "n": len(rows)}
        row["success"], row["success_lo"], row["success_hi"] = stratified_bootstrap(mean_stat, [success], rng)
        row["entries"], row["entries_lo"], row["entries_hi"] = stratified_bootstrap(mean_stat, [entries], rng)
        total = sum(rows[f"steps_{p}"].sum() for p in PHASES)
        row["spell"] = rows.steps_around.sum() / rows.around_entries.sum() if rows.around_entries.sum() else np.nan
        for p in PHASES:
            steps = rows[f"steps_{p}"]
            row[f"share_{p}"] = steps.sum() / total
            row[f"residual_{p}"] = weighted(rows[f"residual_{p}"], steps)
        for name in ("drift_push", "against_push", "bound_push", "clipped_push"):
            row[name] = weighted(rows[name], rows.steps_push)
        out.append(row)
    return pd.DataFrame(out)


def shown(t: pd.DataFrame, labels: dict[str, str] | None = None) -> pd.DataFrame:
    def ci(name, digits=2):
        return ci_cells(t, name, digits)

    cols = {"method": t.method.map(method_labels() if labels is None else labels), "runs": t.runs, "flow scale": [f"{v:g}" for v in t.flow_scale],
            "curves": t.curves, "n": t.n, "success": ci("success"), "around entries / episode": ci("entries"),
            "steps per around spell": [f"{v:.1f}" for v in t.spell]}
    cols |= {f"steps in {p}": [f"{v:.0%}" for v in t[f"share_{p}"]] for p in PHASES}
    cols |= {f"|residual| in {p} (px/s)": [f"{v:.2f}" for v in t[f"residual_{p}"]] for p in PHASES}
    cols |= {"|cell drift| in push (px/s)": [f"{v:.2f}" for v in t.drift_push],
             "residual against the drift in push (px/s)": [f"{v:.2f}" for v in t.against_push],
             "push steps with the residual at its bound": [f"{v:.0%}" for v in t.bound_push],
             "push steps clipped by the envelope": [f"{v:.0%}" for v in t.clipped_push]}
    return pd.DataFrame(cols)


LEGEND = ("Where the residual acts. Per method, flow scale (x the paper's flow bounds and noise) and curves (clover: "
          "the training curve; unseen: square and circle), 20 test seeds per curve and run; runs: training seeds pooled. "
          "Phases are the nominal MPC's: approach (to the push point), around (going round the cell to get behind it "
          "again), push (in contact). around entries: switches into `around` from another phase (the push side lost, "
          "however briefly), per episode; steps per around spell: all the steps in `around` over those entries. "
          f"Mean [95% interval, stratified bootstrap over runs and seeds, {N_BOOT} resamples]. "
          "steps in: the share of all the cell's steps. |residual|: mean |u - u_nom| over the steps in the phase (px/s; "
          "u after the speed envelope, u_nom the MPC's; the bound alpha * v_max is 15 px/s per axis at alpha = 0.30). "
          "|cell drift|: the flow's mean drag on the cell over the push steps, c_c |u_f(p_c)| (px/s), what the push "
          f"must cancel; residual against the drift: the mean component of u - u_nom opposite to it. at its bound: the "
          f"share of push steps with the residual's action at |a| >= {AT_BOUND} on an axis (the MPC has none). "
          "clipped: the share of push steps whose command u_nom + alpha * v_max * a exceeds v_max = 50 px/s, so that "
          "the envelope scales it back.")


def draw(roots, tables: Path | None) -> pd.DataFrame:
    """The table into `tables` (None: not written); returns it."""
    t = shown(table(collect(*roots)))
    if tables is not None:
        write(t, tables / "gating", LEGEND)
    return t


STUDIES = (
    Study("gating", "where the residual acts: MPC, gated and ungated residuals x 4 flows x 3 curves, traced",
          tables=lambda results, out: draw([results / "gating"], out), sweep="runs/gating",
          publish=Publish(format="parquet", phases=True), blas_pin=True),
)
