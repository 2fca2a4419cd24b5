"""Every study, each declared once in its own module (its `STUDIES`): its experiment, where its
sweep writes, how its rows are published, and which tables and figures it draws from them.

    python -m analysis <study> run [overrides ...]    the experiment, then publish
    python -m analysis <study> publish                 the sweep's rows into analysis/results/<study>
    python -m analysis <study|all> tables [--out DIR]  its tables from analysis/results
    python -m analysis <study|all> figures [--out DIR] its figures from analysis/results
    python -m analysis list                            the studies

A study named `x` runs `conf/experiment/x.yaml` (whose `hydra.sweep.dir` is the study's `sweep`)
and publishes into `analysis/results/x/`; `make <x with dashes>` is `python -m analysis x run`.
A new study is a module with its drawing functions and `STUDIES = (Study(...),)`, named below,
plus its experiment YAML (docs/extending.md).
"""

from __future__ import annotations

from importlib import import_module

# in the order `all` draws them
MODULES = ("main_table", "alpha_sweep", "robustness", "generalisation", "stress", "gating", "learning_curve",
           "mpc_tuning", "perception", "calibration", "actuation", "curves_figure")

STUDIES = {s.name: s for module in MODULES for s in import_module(f"analysis.{module}").STUDIES}
