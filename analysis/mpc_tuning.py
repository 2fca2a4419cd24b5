"""The MPC and the PID tuned under stress: the tables of their Optuna trials, from their episode rows.

    python -m analysis mpc_tuning tables [--out DIR]   (from analysis/results)
    python -m analysis pid_tuning tables [--out DIR]

Each trial of `experiment=mpc_tuning` evaluates the nominal MPC with one set of its own parameters
on the validation seeds 1000-1049 under the stress training's randomisation (clover, flow scale ~
U[1, 2.5] and the training resets at every episode). Its score is the objective Optuna maximised
(micropush.jobs.eval.objective: the success rate, ties broken by the mean |CTE| at 0.01 per px).
The table lists the best trials by score with their success [95% percentile-bootstrap CI over
the seeds] and parameters; conf/controller/mpc_stress.yaml ships the best, which the stress study
then runs as the contender `mpc_stress` on the test seeds. Below the trials, from
`experiment=mpc_reference` on the same 50 episodes: the MPC with its paper-flow parameters (what
the tuning changes) and with the shipped ones (which repeat rank 1's episodes).
"""

from __future__ import annotations

from pathlib import Path

import pandas as pd

from analysis.collect import collect
from analysis.render import ci_cells, write
from analysis.stats import bootstrap_ci, keyed_rng
from analysis.study import Publish, Study
from micropush.task.metrics import objective

# the parameters each tuning searched (conf/experiment/<controller>_tuning.yaml)
PARAMS = {"mpc": ("aim_distance", "weight_robot", "weight_smooth", "v_ref", "return_gain", "gate_deg", "orbit_angle_deg"),
          "pid": ("v_push", "kp", "ki", "kd", "gate_deg", "orbit_angle_deg", "clearance")}
SHOWN = 10  # trials in the table


def trials(df: pd.DataFrame, controller: str = "mpc") -> pd.DataFrame:
    """One row per trial (its parameter set), best score first."""
    keys = [f"controller.{p}" for p in PARAMS[controller]]
    rows = []
    for values, g in df.groupby(keys, sort=False):
        success, lo, hi = bootstrap_ci(g.success.to_numpy(), keyed_rng("mpc_tuning", *values))
        rows.append({"score": objective(g), "success": success, "success_lo": lo, "success_hi": hi,
                     "cte": float(g.cte_mean.mean()), "n": len(g), **dict(zip(PARAMS[controller], values))})
    return pd.DataFrame(rows).sort_values("score", ascending=False, kind="stable").reset_index(drop=True)


REFERENCES = {"mpc": {"mpc": "paper-flow MPC (mpc.yaml)", "mpc_stress": "shipped (mpc_stress.yaml)"},
              "pid": {"pid": "paper-flow PID (pid.yaml)", "pid_stress": "shipped (pid_stress.yaml)"}}
WHAT = {"mpc": "the nominal MPC's", "pid": "the PID's"}


# where each tuning ran, and the file that ships its rank 1
CONDITIONS = {"stress": ("the stress training's randomisation (clover, flow scale ~ U[1, 2.5] per episode)", "{c}_stress"),
              "observed": ("the stress training's randomisation (clover, flow scale ~ U[1, 2.5] per episode), "
                           "reading the drift observer's estimate", "{c}_observed"),
              "rig": ("the rig's conditions (clover, the camera at 24 fps with its delay predictor, latency ~ 0-3 "
                      "frames and flow scale ~ U[1, 2.5] per episode)", "{c}_rig")}


def draw(roots, tables: Path | None, references=(), controller: str = "mpc", condition: str = "stress") -> pd.DataFrame:
    """The table of `controller`'s tuning into `tables` (None: not written), the trials of `roots`
    and then the controllers of REFERENCES found in `references`; returns it. `condition`: a key
    of CONDITIONS, where the trials ran."""
    params = PARAMS[controller]
    t = trials(collect(*roots), controller)
    shown = t.head(SHOWN).copy()
    shown.insert(0, "rank", [str(r) for r in range(1, len(shown) + 1)])
    if references:
        ref = collect(*references)
        rows = [trials(ref[ref.controller == name], controller).assign(rank=label)
                for name, label in REFERENCES[controller].items() if (ref.controller == name).any()]
        shown = pd.concat([shown, *rows], ignore_index=True)
    shown["success"] = ci_cells(shown, "success", 3)
    shown = shown.drop(columns=["success_lo", "success_hi"])
    for col in ("score", "cte", *params):
        shown[col] = [f"{v:.4g}" if col == "weight_smooth" else f"{v:.3f}" for v in shown[col]]
    where, shipped = CONDITIONS[condition]
    note = (f"The {SHOWN} best of {len(t)} Optuna trials (TPE, seed 0) of {WHAT[controller]} parameters on validation "
            f"seeds 1000-1049 under {where}. "
            "score: success - 0.01 x mean |CTE| (px), what the sweep maximised; success: mean [95% percentile-bootstrap "
            f"CI over the seeds]; cte: whole-episode mean |CTE| (px). Rank 1 is conf/controller/"
            f"{shipped.format(c=controller)}.yaml.")
    if references:
        note += (f" The last rows: the {controller.upper()} with its paper-flow parameters and with the shipped tuning on "
                 "the same episodes (experiment=mpc_reference).")
    if tables is not None:
        write(shown, tables / (f"{controller}_tuning" if condition == "stress" else f"{controller}_{condition}_tuning"),
              note)
    return shown


STUDIES = (
    Study("mpc_tuning", "the nominal MPC's own parameters tuned under the stress randomisation (Optuna trials)",
          tables=lambda results, out: draw([results / "mpc_tuning"], out, [results / "mpc_reference"]),
          sweep="runs/mpc_tuning", publish=Publish(format="parquet"), blas_pin=True, needs=("mpc_reference",)),
    Study("pid_tuning", "the PID's own parameters tuned under the stress randomisation (Optuna trials, the MPC's budget)",
          tables=lambda results, out: draw([results / "pid_tuning"], out, [results / "mpc_reference"], controller="pid"),
          sweep="runs/pid_tuning", publish=Publish(format="parquet"), blas_pin=True, needs=("mpc_reference",)),
    Study("pid_observed_tuning", "the PID with the drift observer's estimate fed forward, tuned under the stress randomisation",
          tables=lambda results, out: draw([results / "pid_observed_tuning"], out, controller="pid", condition="observed"),
          sweep="runs/pid_observed_tuning", publish=Publish(format="parquet"), blas_pin=True),
    Study("mpc_reference", "the MPC's and the PID's paper-flow and stress-tuned parameters on the tunings' validation episodes",
          sweep="runs/mpc_reference", publish=Publish(keep="controller"), blas_pin=True),
)
