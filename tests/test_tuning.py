"""The MPC tuning study is a real Hydra Optuna multirun whose score is each job's objective."""

import subprocess
import sys
from pathlib import Path

import pandas as pd
import pytest
import yaml

from micropush.jobs.eval import objective

ROOT = Path(__file__).resolve().parent.parent


def test_an_optuna_sweep_scores_each_trial_by_its_episodes_and_names_the_best(tmp_path):
    out = tmp_path / "tune"
    p = subprocess.run([sys.executable, "-m", "micropush.run", "experiment=mpc_tuning", "hydra.sweeper.n_trials=2",
                        "hydra.sweeper.n_jobs=1", "eval.episodes=2", "task.max_steps=150", f"hydra.sweep.dir={out}"],
                       cwd=ROOT, capture_output=True, text=True, timeout=600)
    assert p.returncode == 0, p.stderr[-3000:]
    result = yaml.safe_load((out / "optimization_results.yaml").read_text())
    trials = {d.name: pd.read_csv(d / "episodes.csv") for d in out.iterdir() if (d / "episodes.csv").exists()}
    assert len(trials) == 2
    scores = {name: objective(ep) for name, ep in trials.items()}
    assert result["best_value"] == pytest.approx(max(scores.values()))
    best = trials[max(scores, key=scores.get)]
    assert set(result["best_params"]) == {f"controller.{k}" for k in (
        "aim_distance", "weight_robot", "weight_smooth", "v_ref", "return_gain", "gate_deg", "orbit_angle_deg")}
    for key, value in result["best_params"].items():
        assert best[key].iloc[0] == pytest.approx(value)
    # the trials ran under the stress training's randomisation, on validation seeds
    assert list(best.seed) == [1000, 1001] and best["task.randomize"].all()
    assert best["task.plant_ranges.flow_scale"].iloc[0] == "[1.0, 2.5]"


def test_the_tuning_table_ranks_trials_by_the_objective(tmp_path):
    from analysis.mpc_tuning import PARAMS, trials

    rows = []
    for i, (success, cte) in enumerate(((1, 2.0), (0, 1.0), (1, 1.0), (1, 3.0))):
        trial = i // 2  # two trials of two episodes: (1, 0) and (1, 1)
        rows.append({"success": success, "cte_mean": cte, **{f"controller.{p}": float(trial) for p in PARAMS["mpc"]}})
    t = trials(pd.DataFrame(rows))
    assert list(t.aim_distance) == [1.0, 0.0] and list(t.n) == [2, 2]
    assert t.score.tolist() == pytest.approx([1.0 - 0.01 * 2.0, 0.5 - 0.01 * 1.5])
    assert t.success_lo[0] == t.success_hi[0] == 1.0 and t.success_lo[1] < 0.5 < t.success_hi[1]


def test_the_shipped_stress_tuned_mpc_is_the_best_committed_trial():
    from analysis.collect import collect
    from analysis.mpc_tuning import PARAMS, trials
    from micropush.config import compose_config

    best = trials(collect(ROOT / "analysis" / "results" / "mpc_tuning")).iloc[0]
    shipped = compose_config(["controller=mpc_stress"]).controller
    for p in PARAMS["mpc"]:
        assert shipped[p] == best[p], p  # exactly the trial's values, not rounded
    assert best.n == 50 and shipped.horizon == compose_config(["controller=mpc"]).controller.horizon


def test_the_reference_rows_rerun_the_tunings_episodes_and_the_shipped_mpc_repeats_its_best():
    """experiment=mpc_reference runs the tuning's 50 validation episodes again: with the shipped
    parameters each episode is the best trial's, seed by seed; with the paper-flow ones they differ."""
    from analysis.collect import collect
    from analysis.mpc_tuning import PARAMS

    tuning = collect(ROOT / "analysis" / "results" / "mpc_tuning")
    ref = collect(ROOT / "analysis" / "results" / "mpc_reference")
    shipped = ref[ref.controller == "mpc_stress"].set_index("seed").sort_index()
    best = tuning
    for p in PARAMS["mpc"]:
        best = best[best[f"controller.{p}"] == shipped[f"controller.{p}"].iloc[0]]
    best = best.set_index("seed").sort_index()
    assert list(shipped.index) == list(range(1000, 1050)) == list(best.index)
    for col in ("success", "cte_mean", "steps"):
        assert (shipped[col] == best[col]).all(), col
    paper = ref[ref.controller == "mpc"].set_index("seed").sort_index()
    assert list(paper.index) == list(shipped.index) and (paper["controller.aim_distance"] == 5.0).all()
    assert not (paper.cte_mean == shipped.cte_mean).all()
    assert shipped["task.randomize"].all() and (shipped["task.plant_ranges.flow_scale"] == "[1.0, 2.5]").all()
