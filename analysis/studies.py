"""Every study, declared once: its experiment, where its sweep writes, how its rows are
published, and which tables and figures it draws from them.

    python -m analysis <study> run [overrides ...]    the experiment, then publish
    python -m analysis <study> publish                 the sweep's rows into analysis/results/<study>
    python -m analysis <study|all> tables [--out DIR]  its tables from analysis/results
    python -m analysis <study|all> figures [--out DIR] its figures from analysis/results
    python -m analysis list                            the studies

A study named `x` runs `conf/experiment/x.yaml` (whose `hydra.sweep.dir` is the study's `sweep`)
and publishes into `analysis/results/x/`; `make <x with dashes>` is `python -m analysis x run`.
A new study is one `Study` here plus its experiment YAML and its drawing functions.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

RESULTS = Path("analysis/results")


@dataclass(frozen=True)
class Study:
    name: str
    about: str
    tables: Callable[[Path, Path], None] | None = None    # (results root, out dir)
    figures: Callable[[Path, Path], None] | None = None   # (results root, out dir)
    sweep: str | None = None                              # the experiment's hydra.sweep.dir; None: no experiment
    publish: tuple[str, ...] = ("--trace-seeds", "")      # analysis.publish's flags for its rows
    trainings: tuple[str, str] | None = None              # (results subdir, train-dir pattern) of its training logs
    blas_pin: bool = False                                # run with OpenBLAS's Haswell kernels (its rows were)
    failed_jobs_ok: bool = False                          # publish what arrived when some jobs fail
    needs: tuple[str, ...] = field(default=())            # other studies whose results it reads


def _main_tables(results: Path, out: Path) -> None:
    from analysis import tables

    tables.draw([results / "main_table"], out)


def _main_figures(results: Path, out: Path) -> None:
    from analysis import figures

    figures.draw([results / "main_table"], out)


def _alpha(results: Path, tables: Path | None, figures: Path | None) -> None:
    from analysis import alpha_sweep

    training = results / "training"
    alpha_sweep.draw([results / "alpha_sweep"], results / "main_table", training if training.exists() else None,
                     tables, figures)


def _robustness(results: Path, tables: Path | None, figures: Path | None) -> None:
    from analysis import robustness

    robustness.draw([results / "robustness"], tables, figures)


def _generalisation(results: Path, tables: Path | None, figures: Path | None) -> None:
    from analysis import generalisation

    generalisation.draw([results / "generalisation"], tables, figures)


def _stress(results: Path, tables: Path | None, figures: Path | None) -> None:
    from analysis import stress

    stress.draw([results / "stress_eval"], results / "stress_training", tables, figures)


def _gating(results: Path, out: Path) -> None:
    from analysis import gating

    gating.draw([results / "gating"], out)


def _learning(results: Path, tables: Path | None, figures: Path | None) -> None:
    from analysis import learning_curve

    learning_curve.draw([results / "learning_curve"], results / "stress_eval", tables, figures)


def _calibration(results: Path, tables: Path | None, figures: Path | None) -> None:
    from analysis import calibration

    calibration.draw([results / "calibration"], results / "calibration" / "fit.json", tables, figures,
                     results / "calibration" / "recovery.csv")


def _curves(results: Path, out: Path) -> None:
    import matplotlib

    from analysis import curves_figure

    matplotlib.rcdefaults()  # drawn in matplotlib's own style, not the seaborn theme of the studies before it
    curves_figure.draw(out)


def _perception(results: Path, tables: Path | None, figures: Path | None) -> None:
    from analysis import perception

    perception.draw([results / "perception"], tables, figures)


def _perception_optics(results: Path, tables: Path | None, figures: Path | None) -> None:
    from analysis import perception

    perception.draw_optics([results / "perception_optics"], tables, figures)


def _tables_of(draw):
    return lambda results, out: draw(results, out, None)


def _mpc_tuning(results: Path, out: Path) -> None:
    from analysis import mpc_tuning

    mpc_tuning.draw([results / "mpc_tuning"], out, [results / "mpc_reference"])


def _pid_tuning(results: Path, out: Path) -> None:
    from analysis import mpc_tuning

    mpc_tuning.draw([results / "pid_tuning"], out, [results / "mpc_reference"], controller="pid")


def _figures_of(draw):
    return lambda results, out: draw(results, None, out)


STUDIES = {s.name: s for s in (
    Study("main_table", "the main comparison: PID, MPC, flow-aware MPC, ResRL-MPC x 3 curves x 20 seeds",
          _main_tables, _main_figures, sweep="runs/main_table", publish=()),
    Study("alpha_sweep", "the paper's alpha sweep: ResRL-MPC trained on clover per alpha, 20 seeds each",
          _tables_of(_alpha), _figures_of(_alpha), sweep="runs/alpha_sweep",
          publish=("--trace-seeds", "", "--keep", "controller.alpha,policy.protocol,policy.seed"),
          trainings=("training", "clover_alpha*"), needs=("main_table",)),
    Study("robustness", "4 controllers x clover, square x 21 stress levels x 20 seeds",
          _tables_of(_robustness), _figures_of(_robustness), sweep="runs/robustness",
          publish=("--trace-seeds", "", "--format", "parquet")),
    Study("generalisation", "4 controllers x 6 unseen curves x 20 seeds",
          _tables_of(_generalisation), _figures_of(_generalisation), sweep="runs/generalisation"),
    Study("stress_eval", "every contender on the flow axis x clover, square, circle x 20 seeds",
          _tables_of(_stress), _figures_of(_stress), sweep="runs/stress_eval",
          publish=("--trace-seeds", "", "--format", "parquet", "--keep", "contender"),
          trainings=("stress_training", "stress_*"), blas_pin=True, failed_jobs_ok=True),
    Study("gating", "where the residual acts: MPC, gated and ungated residuals x 4 flows x 3 curves, traced",
          _gating, None, sweep="runs/gating", publish=("--trace-seeds", "", "--format", "parquet", "--phases"),
          blas_pin=True),
    Study("learning_curve", "each training's validation snapshots on the stress test cells",
          _tables_of(_learning), _figures_of(_learning), sweep="runs/learning_curve",
          publish=("--trace-seeds", "", "--format", "parquet", "--keep", "controller.policy"), blas_pin=True,
          needs=("stress_eval",)),
    Study("mpc_tuning", "the nominal MPC's own parameters tuned under the stress randomisation (Optuna trials)",
          _mpc_tuning, None, sweep="runs/mpc_tuning", publish=("--trace-seeds", "", "--format", "parquet"),
          blas_pin=True, needs=("mpc_reference",)),
    Study("pid_tuning", "the PID's own parameters tuned under the stress randomisation (Optuna trials, the MPC's budget)",
          _pid_tuning, None, sweep="runs/pid_tuning", publish=("--trace-seeds", "", "--format", "parquet"),
          blas_pin=True, needs=("mpc_reference",)),
    Study("mpc_reference", "the MPC's and the PID's paper-flow and stress-tuned parameters on the tunings' validation episodes",
          None, None, sweep="runs/mpc_reference", publish=("--trace-seeds", "", "--keep", "controller"), blas_pin=True),
    Study("perception", "5 controllers with state sensing and a camera (60, 24 fps; 0-3 frames late) x 2 flows x 20 seeds",
          _tables_of(_perception), _figures_of(_perception), sweep="runs/perception",
          publish=("--trace-seeds", "", "--format", "parquet"), blas_pin=True),
    Study("perception_optics", "the tracker's error and misses under 9 optics (blur, noise, contrast), the PID x 5 seeds",
          _tables_of(_perception_optics), _figures_of(_perception_optics), sweep="runs/perception_optics",
          publish=("--trace-seeds", "")),
    Study("calibration", "the sim-to-real recipe: controllers built for the nominal and the calibrated plant, on a hidden rig",
          _tables_of(_calibration), _figures_of(_calibration), sweep="runs/calibration",
          publish=("--trace-seeds", "", "--format", "parquet", "--keep", "recipe.name"), failed_jobs_ok=True),
    Study("curves", "the reference curves of conf/curve (no experiment)", None, _curves),
)}
