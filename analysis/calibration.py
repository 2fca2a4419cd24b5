"""The sim-to-real recipe in simulation: does calibrating the plant win back what the mismatch cost?

    python -m analysis calibration run          (experiment=calibration: conf/recipe x clover, square x 20 seeds)
    python -m analysis calibration tables|figures

Two tables. calibration_fit: each fitted quantity's hidden value (conf/simulator/rig_hidden.yaml),
nominal value, fit and 95% interval, from analysis/results/calibration/fit.json (what
`make calibration-fit` wrote), and the prediction errors of the fitted and the nominal plant
against the recordings' noise floor. calibration: per recipe (conf/recipe) and curve, the success
rate and the whole-episode mean |CTE| with 95% intervals, the paired difference from the same kind
of controller built for the nominal plant on the hidden rig (what calibration wins back) and, for
those, from the same controller on the nominal plant (what the mismatch cost). The three residual
training seeds pool into one row (60 episodes a curve).
"""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import pandas as pd
from omegaconf import OmegaConf

from analysis.collect import RESULTS, collect
from analysis.render import bars, ci_cells, facets, save, write
from analysis.stats import bootstrap_ci, keyed_rng
from analysis.study import Publish, Study, run_module
from micropush.schema.calibration import FITTABLE

CONF = Path(__file__).resolve().parent.parent / "conf"
RESIDUALS = ("residual_s0", "residual_s1", "residual_s2")
# recipe (or pooled recipes) -> label, its nominal-plant counterpart on the hidden rig, and that
# counterpart's run on the nominal plant
RECIPES = {
    "on_nominal_pid": ("PID on the nominal plant", None, None),
    "on_nominal_mpc": ("MPC on the nominal plant", None, None),
    "on_nominal_resrl": ("ResRL-MPC (shipped) on the nominal plant", None, None),
    "nominal_pid": ("PID, nominal", None, "on_nominal_pid"),
    "nominal_mpc": ("MPC, nominal", None, "on_nominal_mpc"),
    "nominal_resrl": ("ResRL-MPC (shipped), nominal", None, "on_nominal_resrl"),
    "calibrated_mpc": ("MPC, calibrated model", "nominal_mpc", None),
    "tuned_mpc": ("MPC tuned on the calibrated plant", "nominal_mpc", None),
    "residual": ("ResRL-MPC trained on the calibrated plant (3 seeds)", "nominal_resrl", None),
}
FITTED_ORDER = FITTABLE  # the tables list the fitted quantities in the schema's order


def pooled(episodes: pd.DataFrame) -> pd.DataFrame:
    """The episodes with `recipe`: recipe.name, the residual seeds as one ("residual"); `seed` then
    numbers each residual training's 20 episodes apart, so that pairing stays per episode."""
    name = episodes["recipe.name"].astype(str)
    return episodes.assign(recipe=np.where(name.isin(RESIDUALS), "residual", name))


def _paired(cell: pd.DataFrame, base: pd.DataFrame, col: str, key) -> tuple[float, float, float]:
    """cell - base on the seeds both ran (a pooled cell: each of its runs against the same base episode)."""
    b = base.set_index("seed")[col]
    c = cell[cell.seed.isin(b.index)]
    return bootstrap_ci((c[col].to_numpy(float) - b.loc[c.seed].to_numpy(float)), keyed_rng(*key))


def summary(episodes: pd.DataFrame) -> pd.DataFrame:
    ep = pooled(episodes)
    rows = []
    for recipe, (label, counterpart, reference) in RECIPES.items():
        for curve in ("clover", "square"):
            cell = ep[(ep.recipe == recipe) & (ep.curve == curve)]
            if cell.empty:
                continue
            row = {"recipe": recipe, "label": label, "curve": curve, "n": len(cell)}
            for col, name in (("success", "success"), ("cte_mean", "cte")):
                m, lo, hi = bootstrap_ci(cell[col].to_numpy(float), keyed_rng("calibration", recipe, curve, col))
                row |= {name: m, f"{name}_lo": lo, f"{name}_hi": hi}
                for other, tag in ((counterpart, "won"), (reference, "cost")):
                    base = ep[(ep.recipe == other) & (ep.curve == curve)] if other else ep.iloc[:0]
                    m = lo = hi = np.nan
                    if len(base):
                        m, lo, hi = _paired(cell, base, col, ("calibration-paired", recipe, other, curve, col))
                    row |= {f"{tag}_{name}": m, f"{tag}_{name}_lo": lo, f"{tag}_{name}_hi": hi}
            rows.append(row)
    return pd.DataFrame(rows)


def plant(name: str) -> dict:
    """A simulator option's values (its defaults merged), read from conf/simulator."""
    node = OmegaConf.load(CONF / "simulator" / f"{name}.yaml")
    base = OmegaConf.load(CONF / "simulator" / "default.yaml") if name != "default" else OmegaConf.create()
    merged = OmegaConf.merge(base, node)
    return {k: v for k, v in OmegaConf.to_container(merged).items() if k != "defaults"}


def fit_table(fit: dict) -> pd.DataFrame:
    hidden = plant("rig_hidden")
    rows = []
    for k in FITTED_ORDER:
        if k not in fit["fit"]:
            continue
        v, (lo, hi) = fit["values"][k], fit["intervals"][k]
        truth = float(hidden[k])
        fmt = (lambda x: f"{x:.0f}") if k == "latency_steps" else (lambda x: f"{x:.4g}")
        rows.append({"quantity": k, "hidden rig": fmt(truth), "nominal": fmt(fit["nominal"][k]), "fitted": fmt(v),
                     "95% interval": f"[{fmt(lo)}, {fmt(hi)}]", "covers": "yes" if lo <= truth <= hi else "no",
                     "error": "exact" if k == "latency_steps" and v == truth else f"{(v / truth - 1) * 100:+.1f}%"})
    return pd.DataFrame(rows)


def recovery_table(rec: pd.DataFrame) -> pd.DataFrame:
    """Per fitted quantity over the synthetic datasets: the relative error, the share within 5%,
    the share of intervals that cover the truth (with its 95% bootstrap interval over datasets),
    the share reported identified and, of those, the share within 5%."""
    rows = []
    for q in [k for k in FITTED_ORDER if k in set(rec.quantity)]:
        r = rec[rec.quantity == q]
        err = r.rel_error.abs()
        exact = q == "latency_steps"
        within = (err == 0) if exact else (err <= 0.05)
        m, lo, hi = bootstrap_ci(r.covered.to_numpy(float), keyed_rng("calibration-recovery", q, "covered"))
        rows.append({"quantity": q, "datasets": len(r),
                     "median abs error": "exact" if exact and err.max() == 0 else
                     (f"{err.median():.0f} frame(s)" if exact else f"{err.median() * 100:.1f}%"),
                     "max abs error": f"{err.max():.0f} frame(s)" if exact else f"{err.max() * 100:.1f}%",
                     "within 5% (latency: exact)": f"{within.mean():.2f}",
                     "intervals covering the truth [95% CI]": f"{m:.2f} [{lo:.2f}, {hi:.2f}]",
                     "reported identified": f"{r.identified.mean():.2f}",
                     # the criterion: what the report calls identified is recovered
                     "within 5% where reported identified": f"{within[r.identified].mean():.2f}" if r.identified.any() else "-"})
    return pd.DataFrame(rows)


def draw(roots: list[Path], fit_file: Path, tables: Path | None, figures: Path | None,
         recovery: Path | None = None) -> None:
    episodes = collect(*roots)
    t = summary(episodes)
    fit = json.loads(fit_file.read_text())
    if tables is not None:
        err = fit["rms_error_px"]
        ft = fit_table(fit)
        note = (f"python -m micropush.calibrate on {len(fit['recordings'])} one-minute recordings of the excitation protocol "
                f"on the hidden rig ({fit['frames']} frames at {fit['frame_rate']:g} fps, {fit['windows']} rollouts of "
                f"{fit['horizon']} frames, {fit['cpu_s']:.0f} s of CPU); 95% intervals from {fit['bootstrap']} bootstrap "
                f"resamples of the rollout windows. RMS prediction error over the rollouts: fitted plant "
                f"{err['recordings']['fitted']:.3f} px on the fitted recordings and {err['heldout']['fitted']:.3f} px on "
                f"{len(fit['heldout'])} held-out ones (the PID on square, the MPC on circle), against the nominal plant's "
                f"{err['recordings']['nominal']:.3f} and {err['heldout']['nominal']:.3f} px, and a noise floor of "
                f"{fit['noise_floor_px']:.3f} px (position noise {fit['noise']['position_noise']:.3f} px, estimated from the "
                "recordings).")
        write(ft, tables / "calibration_fit", note)
        if recovery is not None and recovery.exists():
            rec = pd.read_csv(recovery)
            per = rec.drop_duplicates("dataset")
            ratio = per.heldout_fitted_px / per.noise_floor_px
            write(recovery_table(rec), tables / "calibration_recovery",
                  f"python -m micropush.recovery: {per.dataset.nunique()} synthetic datasets, each a plant drawn "
                  f"from micropush.recovery.RANGES, {RECOVERY_MINUTES} minutes of the excitation protocol on it "
                  "and one held-out PID episode on square, calibrated from the nominal plant with the defaults (95% "
                  "intervals: 200 bootstrap resamples of the rollout windows, each optimum moved to first order). Held-out RMS "
                  f"prediction error over the noise floor: median {ratio.median():.2f}, max {ratio.max():.2f}, at most 1.5 "
                  f"in {(ratio <= 1.5).mean():.2f} of the datasets (the nominal plant's: median "
                  f"{(per.heldout_nominal_px / per.noise_floor_px).median():.2f}); CPU per calibration: median "
                  f"{per.cpu_s.median():.0f} s.")
        out = pd.DataFrame({
            "controller": t.label, "curve": t.curve, "n": t.n,
            "success [95% CI]": ci_cells(t, "success"),
            "success - built for nominal [95% CI]": ci_cells(t, "won_success", sign=True),
            "success - on the nominal plant [95% CI]": ci_cells(t, "cost_success", sign=True),
            "mean abs CTE, px [95% CI]": ci_cells(t, "cte"),
            "CTE - built for nominal, px [95% CI]": ci_cells(t, "won_cte", sign=True),
        })
        write(out, tables / "calibration", "On the hidden rig (conf/simulator/rig_hidden.yaml) unless said, the paper's "
              "flow, 20 test seeds per curve (the residual: 3 training seeds x 20). 'built for nominal': paired on the "
              "seeds against the same kind of controller built for the nominal plant, on the hidden rig (the calibrated "
              "MPC against the MPC, the calibrated residual against the shipped ResRL-MPC); 'on the nominal plant': "
              "a nominal controller on the hidden rig against itself on the nominal plant (what the mismatch costs).")
    if figures is not None:
        import seaborn as sns

        sns.set_theme(style="whitegrid", context="paper")
        ep = pooled(episodes)
        order = [r for r in RECIPES if r in set(ep.recipe)]
        labels = {r: RECIPES[r][0].replace(" (3 seeds)", "").replace(" on the nominal plant", "\non nominal plant")
                  for r in order}
        long = ep.assign(controller=ep.recipe.map(labels))
        fig, axes = facets(1, 1, (9.0, 3.4))
        bars(axes[0][0], long, "controller", "success", [labels[r] for r in order], hue="curve",
             hue_order=["clover", "square"], key="calibration")
        axes[0][0].set_ylabel("success rate")
        axes[0][0].set_ylim(0, 1.05)
        axes[0][0].tick_params(axis="x", labelrotation=25, labelsize=7)
        axes[0][0].legend(fontsize=8)
        axes[0][0].set_title("On the hidden rig: built for the nominal plant, or for the calibrated one", fontsize=9)
        save(fig, figures, "calibration")


def _draw(results: Path, tables: Path | None, figures: Path | None) -> None:
    root = results / "calibration"
    draw([root], root / "fit.json", tables, figures, root / "recovery.csv")


FIT = Path("runs/calibration_fit")
RECOVERY_MINUTES = 5  # of excitation per recovery dataset: as much as the hidden rig's calibration has
# what the hidden rig records: the excitation protocol (5 x 1 min), and held-out episodes of other
# controllers and curves (the fit's prediction error out of sample)
RECORDED = {
    "excitation": ("controller=excitation", "task.max_cte=1e9", "task.max_steps=3600", "eval.episodes=5"),
    "heldout_pid": ("controller=pid", "curve=square", "eval.seed=100", "eval.episodes=2"),
    "heldout_mpc": ("controller=mpc", "curve=circle", "eval.seed=100", "eval.episodes=2"),
}


def fit_steps() -> int:
    """The recipe's first step (make calibration-fit): record RECORDED on the hidden rig
    (simulator=rig_hidden), calibrate on the excitation recordings, judged on the held-out ones:
    conf/simulator/rig_calibrated.yaml, and its fit in analysis/results/calibration/fit.json."""
    for name, overrides in RECORDED.items():
        rc = run_module("micropush.run", *overrides, "simulator=rig_hidden", "eval.trace=true", "eval.progress=false",
                   f"hydra.run.dir={FIT / name}") or run_module("micropush.record", str(FIT / name))
        if rc:
            return rc

    def recordings(pattern: str) -> str:
        return "[" + ",".join(sorted(p.as_posix() for p in FIT.glob(pattern))) + "]"

    rc = run_module("micropush.calibrate", f"recordings={recordings('excitation/recordings/*.parquet')}",
               f"heldout={recordings('heldout_*/recordings/*.parquet')}", "name=rig_calibrated", "overwrite=true",
               f"out={FIT / 'fit'}")
    if rc:
        return rc
    (RESULTS / "calibration").mkdir(parents=True, exist_ok=True)
    shutil.copyfile(FIT / "fit" / "calibration.json", RESULTS / "calibration" / "fit.json")
    print(f"wrote {RESULTS / 'calibration' / 'fit.json'}")
    return 0


def recovery_steps() -> int:
    """The 20-dataset recovery check (make calibration-recovery): micropush.recovery into
    runs/calibration_recovery, its rows into analysis/results/calibration/recovery.csv."""
    out = Path("runs/calibration_recovery")
    if rc := run_module("micropush.recovery", "--datasets", "20", "--minutes", str(RECOVERY_MINUTES), "--workers", "2",
                   "-o", str(out)):
        return rc
    (RESULTS / "calibration").mkdir(parents=True, exist_ok=True)
    shutil.copyfile(out / "recovery.csv", RESULTS / "calibration" / "recovery.csv")
    print(f"wrote {RESULTS / 'calibration' / 'recovery.csv'}")
    return 0


def ship_residuals() -> int:
    """After the recipe's trainings: each residual into the package (micropush/policies/rig_residual_s<seed>)."""
    for seed in (0, 1, 2):
        if rc := run_module("micropush.ship_policy", f"runs/train/rig_residual_s{seed}"):
            return rc
    return 0


STUDIES = (
    Study("calibration_fit", "the recipe's fit: the excitation protocol and held-out episodes recorded on the hidden rig, calibrated",
          steps=fit_steps),
    Study("calibration_recovery", "does the calibration recover 20 plants it was not told, and do its intervals cover them?",
          steps=recovery_steps),
    Study("calibration_mpc_tuning", "the recipe's MPC: its parameters tuned on the calibrated plant (Optuna)",
          experiment="calibration_mpc_tuning"),
    Study("calibration_pid_tuning", "the recipe's PID: its parameters tuned on the calibrated plant (Optuna)",
          experiment="calibration_pid_tuning"),
    Study("calibration_training", "the recipe's residuals: three train=lean trainings on the calibrated plant, shipped",
          experiment="calibration_training", after=ship_residuals, trainings=("calibration_training", "rig_residual_*")),
    Study("calibration", "the sim-to-real recipe: controllers built for the nominal and the calibrated plant, on a hidden rig",
          tables=lambda results, out: _draw(results, out, None), figures=lambda results, out: _draw(results, None, out),
          sweep="runs/calibration", publish=Publish(format="parquet", keep="recipe.name"), failed_jobs_ok=True),
)
