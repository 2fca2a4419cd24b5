"""The gating study: phase columns from a trace, and the real experiment=gating cut small, through
publish --phases to its table."""

import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from hydra import compose, initialize_config_dir

from analysis.gating import PHASES, phase_columns, shown, table
from micropush.config import CONF_DIR

ROOT = Path(__file__).resolve().parent.parent


def trace(seed, phases, residual, drift=0.0, action=0.0):
    n = len(phases)
    return pd.DataFrame({"seed": seed, "step": np.arange(1, n + 1), "phase": phases,
                         "u_nom_x": 40.0, "u_nom_y": 0.0, "u_x": 40.0 + np.asarray(residual, float), "u_y": 0.0,
                         "cell_drift_x": 0.0, "cell_drift_y": drift, "action_x": action, "action_y": 0.0})


def test_phase_columns_count_steps_entries_and_mean_residual():
    t = pd.concat([
        # starts going round (no loss), pushes, loses the side twice
        trace(0, ["around", "push", "push", "around", "around", "push", "around", "push"], [4, 0, 2, 6, 6, 2, 2, 0]),
        trace(1, ["approach", "push", "push"], [3, 1, 3]),
    ]).sample(frac=1.0, random_state=0)  # the trace's order is restored from (seed, step)
    got = phase_columns(t).set_index("seed")
    assert got.loc[0, ["steps_approach", "steps_around", "steps_push"]].tolist() == [0, 4, 4]
    assert got.loc[0, "around_entries"] == 2
    assert got.loc[0, "residual_around"] == pytest.approx(4.5) and got.loc[0, "residual_push"] == pytest.approx(1.0)
    assert np.isnan(got.loc[0, "residual_approach"])
    assert got.loc[1, "around_entries"] == 0 and got.loc[1, "residual_push"] == pytest.approx(2.0)


def test_push_drift_the_residual_against_it_the_bound_and_the_envelope_count_push_steps_only():
    phases = ["approach", "push", "push", "around", "push", "push"]
    # the drift is along y, the residual along x: none of it against the drift, except where set below
    t = trace(0, phases, [0, 2, 0, 0, 3, 0], drift=[30.0, 4.0, -8.0, 30.0, 6.0, 2.0],
              action=[1.0, -1.0, 0.5, 1.0, 0.99, -0.98])
    t.loc[2, ["u_y"]] = 4.0  # 4 px/s along +y against a drift along -y
    got = phase_columns(t, residual_bound=15.0, v_max=50.0).iloc[0]
    assert got.drift_push == pytest.approx(5.0)  # |4|, |-8|, |6|, |2|: the approach's and around's 30 left out
    assert got.against_push == pytest.approx(1.0)  # (0 + 4 + 0 + 0) / 4
    assert got.bound_push == pytest.approx(0.5)  # -1.0 and 0.99 of the four push actions
    # u_nom = (40, 0): 40 + 15 a exceeds 50 px/s for a = 0.99, not for -1.0, 0.5, -0.98
    assert got.clipped_push == pytest.approx(0.25)
    assert phase_columns(t).iloc[0].clipped_push == 0.0  # no bound, no envelope given: nothing clipped


def test_a_trace_without_the_mpc_phases_is_refused_in_one_line():
    with pytest.raises(ValueError, match=r"phase='' is not one the MPC reports: expected one of"):
        phase_columns(trace(0, ["", ""], [0, 0]))


def test_the_experiment_sweeps_the_mpc_the_gated_seeds_and_the_ablation_with_traces():
    with initialize_config_dir(config_dir=CONF_DIR, version_base="1.3"):
        cfg = compose(config_name="config", overrides=["experiment=gating"], return_hydra_config=True)
    params = cfg.hydra.sweeper.params
    assert cfg.mode == "eval" and cfg.eval.trace
    assert params["+contender"].split(",") == ["mpc", "stress_a030_s0", "stress_a030_s2", "stress_a030_nogate_s0"]
    assert params["stress"].split(",") == ["nominal", "flow_scale_1.5", "flow_scale_2", "flow_scale_3"]


def test_gating_multirun_publish_and_table(tmp_path):
    """The real experiment, two contenders, one cell, two short episodes: the gated residual is zero
    outside the push phase (to float32 rounding), the ungated one is not, and the table reads it.
    Its short settings are off the study's grid: the sweep goes to a directory of its own and
    publish refuses its rows, naming the setting, unless told to take any settings."""
    cmd = [sys.executable, "-m", "micropush.run", "experiment=gating", "+contender=stress_a030_s0,stress_a030_nogate_s0",
           "stress=flow_scale_1.5", "curve=clover", "eval.episodes=2", "task.max_steps=250"]
    p = subprocess.run(cmd, capture_output=True, text=True, cwd=tmp_path, timeout=300)
    assert p.returncode == 0, p.stderr[-3000:]
    assert "eval.episodes=2 task.max_steps=250 is off the grid of experiment=gating" in p.stderr
    (sweep,) = (tmp_path / "runs").glob("gating+*")  # not runs/gating, where the study's rows are published from
    assert not (tmp_path / "runs" / "gating").exists()
    from analysis.publish import publish_eval

    with pytest.raises(SystemExit, match=r"eval.episodes=2 is off the grid of experiment=gating \(contender, stress, curve\)"):
        publish_eval("gating", [str(sweep)], [], tmp_path / "results", "parquet", phases=True, experiments=["gating"])
    assert not (tmp_path / "results").exists()
    publish_eval("gating", [str(sweep)], [], tmp_path / "results", "parquet", phases=True, grid=False)
    rows = pd.read_parquet(tmp_path / "results" / "gating" / "episodes.parquet")
    assert len(rows) == 4 and {f"steps_{p}" for p in PHASES} <= set(rows.columns)
    assert (rows[[f"steps_{p}" for p in PHASES]].sum(axis=1) == rows.steps).all()
    gated, ungated = rows[rows.contender == "stress_a030_s0"], rows[rows.contender == "stress_a030_nogate_s0"]
    outside = ["residual_approach", "residual_around"]
    assert np.nanmax(gated[outside].to_numpy()) < 1e-5
    assert np.nanmax(ungated[outside].to_numpy()) > 1.0
    assert (gated.residual_push > 1.0).all()
    assert (rows.drift_push > 0.0).all() and rows.bound_push.between(0.0, 1.0).all()
    assert (rows.clipped_push > 0.0).all()  # the MPC pushes near v_max: a residual on top is clipped
    t = shown(table(rows))
    assert list(t.method) == ["ResRL-MPC, stress training (a=0.30)", "no contact gate (a=0.30)"]
    assert t["|residual| in approach (px/s)"].iloc[0] == "0.00"
