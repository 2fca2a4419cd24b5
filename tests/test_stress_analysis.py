"""The stress study's statistics: the stratified bootstrap and rliable's probability of improvement."""

import json

import numpy as np
import pandas as pd
import pytest

from analysis.collect import ROOT, method_labels, method_of
from analysis.stats import cube, mean_diff, mean_stat, prob_improvement, recovered_share, stratified_bootstrap
from analysis.stress import table


def test_method_pools_training_seeds():
    assert method_of("stress_a030_s2") == "stress_a030" and method_of("mpc_measured") == "mpc_measured"


def test_probability_of_improvement_counts_runs_and_ties():
    base = np.zeros((1, 2, 4))                  # one run, two tasks, four seeds: success rate 0
    better = np.ones((3, 2, 4))                 # three runs that always succeed
    tied = np.zeros((3, 2, 4))
    mixed = np.zeros((3, 2, 4))
    mixed[0] = 1.0                              # one run of three better, two tied
    rng = np.random.default_rng(0)
    assert stratified_bootstrap(prob_improvement, [better, base], rng)[0] == 1.0
    assert stratified_bootstrap(prob_improvement, [tied, base], rng)[0] == 0.5
    assert stratified_bootstrap(prob_improvement, [mixed, base], rng)[0] == (1.0 + 0.5 + 0.5) / 3


def test_bootstrap_interval_brackets_the_mean_and_paired_diff_of_equal_data_is_zero():
    rng = np.random.default_rng(1)
    x = rng.integers(0, 2, size=(3, 2, 20)).astype(float)
    m, lo, hi = stratified_bootstrap(mean_stat, [x], np.random.default_rng(2))
    assert m == x.mean() and lo <= m <= hi and hi - lo > 0
    d = stratified_bootstrap(mean_diff, [x[:1], x[:1]], np.random.default_rng(3))
    assert d == (0.0, 0.0, 0.0)


def test_table_pools_runs_and_skips_incomplete_cells():
    rows = []
    for contender, p in (("mpc", 0.5), ("stress_a030_s0", 1.0), ("stress_a030_s1", 0.0)):
        for curve in ("clover", "square", "circle"):
            for seed in range(4):
                rows.append({"contender": contender, "flow.scale": 2.0, "curve": curve, "seed": seed,
                             "success": float(seed < 4 * p), "cte_mean": 1.0})
    df = pd.DataFrame(rows)
    t = table(df.drop(df[(df.contender == "stress_a030_s1") & (df.curve == "circle") & (df.seed == 3)].index))
    got = t.set_index(["method", "curves"])
    assert got.loc[("stress_a030", "clover"), "runs"] == 2
    assert got.loc[("stress_a030", "clover"), "success"] == 0.5
    assert got.loc[("stress_a030", "clover"), "p_improve"] == 0.5      # one run better, one worse
    assert ("stress_a030", "unseen") not in got.index                   # a missing episode: no cell
    assert cube(df[df.contender == "mpc"], "success", ("clover",)).shape == (1, 1, 4)


def test_publish_stress_training_copies_only_the_stress_logs(tmp_path):
    from analysis.publish import publish_training

    for name in ("stress_a030_s0", "resrl_clover_a015_s0"):
        (tmp_path / "train" / name).mkdir(parents=True)
        pd.DataFrame({"step": [5000], "val_success": [0.5]}).to_csv(tmp_path / "train" / name / "eval.csv", index=False)
        pd.DataFrame({"step": [5000], "seed": [1000]}).to_csv(tmp_path / "train" / name / "validation.csv", index=False)
    pd.DataFrame({"seed": [1000], "success": [1]}).to_csv(
        tmp_path / "train" / "stress_a030_s0" / "validation_reference.csv", index=False)
    written = publish_training([str(tmp_path / "train")], tmp_path / "out", "stress_training", "stress_*")
    assert [(p.parent.name, p.name) for p in written] == [
        ("stress_a030_s0", name) for name in ("eval.csv", "validation.csv", "validation_reference.csv", "manifest.json")]
    assert (tmp_path / "out" / "stress_training" / "stress_a030_s0" / "validation_reference.csv").exists()
    listed = json.loads((tmp_path / "out" / "stress_training" / "stress_a030_s0" / "manifest.json").read_text())
    assert [f["file"] for f in listed["files"]] == ["eval.csv", "validation.csv", "validation_reference.csv"]


def test_training_figure_shows_a_single_logged_row_and_the_mpc_reference(tmp_path, monkeypatch):
    import analysis.stress as stress

    run = tmp_path / "stress_a030_s2"
    run.mkdir()
    pd.DataFrame({"step": [10000], "eval_success": [0.5], "eval_return": [-106.0], "eval_cte": [1.9]}).to_csv(
        run / "eval.csv", index=False)
    pd.DataFrame({"reference": ["mpc"], "eval_success": [0.6], "eval_return": [-104.0], "eval_cte": [1.93]}).to_csv(
        run / "eval_reference.csv", index=False)
    drawn = []
    monkeypatch.setattr(stress, "save", lambda fig, out, name: drawn.append(fig))
    stress.training_figure(tmp_path, tmp_path / "figures")
    lines = [line for ax in drawn[0].axes for line in ax.get_lines()]
    # a one-point line without a marker draws nothing
    points = [line for line in lines if line.get_marker() == "o"]
    assert len(points) == 3 and all(len(line.get_xdata()) == 1 for line in points)
    # the MPC alone, a level line in each panel
    levels = [tuple(line.get_ydata()) for line in lines if line.get_linestyle() == ":"]
    assert levels == [(0.6, 0.6), (-104.0, -104.0), (1.93, 1.93)]


def test_share_of_the_flow_aware_gain():
    base, ref = np.zeros((1, 2, 10)), np.ones((1, 2, 10))
    half = np.zeros((2, 2, 10))
    half[0] = 1.0                                # one run of two as good as the reference, one as the MPC
    rng = np.random.default_rng(0)
    assert stratified_bootstrap(recovered_share, [ref, base, ref], rng)[0] == 1.0
    assert stratified_bootstrap(recovered_share, [base, base, ref], rng)[0] == 0.0
    assert stratified_bootstrap(recovered_share, [half, base, ref], rng)[0] == 0.5
    assert np.isnan(stratified_bootstrap(recovered_share, [ref, base, base], rng)[0])  # no gain to share


def test_bootstrap_resamples_the_runs_of_a_several_run_baseline_too():
    x = np.zeros((1, 2, 10))
    two = np.zeros((2, 2, 10))
    two[0] = 1.0                                  # runs of success 1 and 0: their mean 0.5
    d, lo, hi = stratified_bootstrap(mean_diff, [x, two], np.random.default_rng(0))
    # a baseline kept at its first run would give the interval [-1, -1] around a point of -0.5
    assert d == -0.5 and lo < -0.5 < hi


def test_an_ablation_is_read_against_the_stress_trained_residual():
    rows = []
    rates = {"mpc": 0.25, "stress_a030_s0": 0.5, "stress_a030_s1": 0.75, "stress_a030_nogate_s0": 0.25}
    for contender, p in rates.items():
        for curve in ("clover", "square", "circle"):
            for seed in range(8):
                rows.append({"contender": contender, "flow.scale": 2.0, "curve": curve, "seed": seed,
                             "success": float(seed < 8 * p), "cte_mean": 1.0})
    got = table(pd.DataFrame(rows)).set_index(["method", "curves"])
    nogate = got.loc[("stress_a030_nogate", "clover")]
    assert nogate.d_main == 0.25 - 0.625 and nogate.d_main_lo <= nogate.d_main <= nogate.d_main_hi
    assert nogate.d_success == 0.0                                  # as good as the MPC here
    assert pd.isna(got.loc[("stress_a030", "clover"), "d_main"])    # the reference itself: no entry


def test_publish_keeps_the_committed_rows_of_contenders_it_could_not_rerun(tmp_path, capsys):
    from analysis.publish import publish_eval

    def rows(contender, success):
        return pd.DataFrame({"contender": contender, "controller": "resrl", "curve": "clover", "seed": [0, 1],
                             "success": success})

    out = tmp_path / "results"
    (out / "stress_eval").mkdir(parents=True)
    pd.concat([rows("mpc", 0.0), rows("stress_a030_s1", 1.0)]).to_parquet(out / "stress_eval" / "episodes.parquet")
    run = tmp_path / "runs" / "job0"
    run.mkdir(parents=True)
    pd.concat([rows("mpc", 0.5), rows("stress_a030_s0", 0.25)]).to_csv(run / "episodes.csv", index=False)

    publish_eval("stress_eval", [str(tmp_path / "runs")], [], out, "parquet", keep="contender", grid=False)
    got = pd.read_parquet(out / "stress_eval" / "episodes.parquet").groupby("contender").success.agg(["size", "mean"])
    # mpc was rerun: its rows are the new ones only; s1 was not: its published rows stay
    assert got.to_dict("index") == {"mpc": {"size": 2, "mean": 0.5}, "stress_a030_s0": {"size": 2, "mean": 0.25},
                                    "stress_a030_s1": {"size": 2, "mean": 1.0}}
    assert "kept the committed rows of contender=stress_a030_s1" in capsys.readouterr().out

    publish_eval("stress_eval", [str(tmp_path / "runs")], [], out, "parquet", grid=False)  # without --keep: the runs alone
    assert set(pd.read_parquet(out / "stress_eval" / "episodes.parquet").contender) == {"mpc", "stress_a030_s0"}


def test_steps_label_says_of_how_many_steps_a_snapshot_is():
    from analysis.collect import steps_label

    rows = pd.DataFrame({"contender": ["a", "b", "c"], "policy.steps": [500000, 265000, 265000],
                         "policy.total_steps": [500000, 500000, np.nan]})
    assert steps_label(rows) == "500k, 265k of 500k, 265k of ?"
    assert steps_label(rows.drop(columns=["policy.steps"])) == "-"


def test_stratified_bootstrap_is_the_2_5_and_97_5_percentiles_of_its_resamples():
    data = np.random.default_rng(2).random((3, 2, 20))  # runs x tasks x seeds
    point, lo, hi = stratified_bootstrap(mean_stat, [data], np.random.default_rng(4), n_boot=1000)
    rng = np.random.default_rng(4)  # the same draws, by hand
    runs = rng.integers(0, 3, size=(1000, 2, 3))
    seeds = rng.integers(0, 20, size=(1000, 2, 20))
    t = np.arange(2)[None, :, None, None]
    values = data[runs[..., None], t, seeds[:, :, None, :]].mean(axis=(1, 2, 3))
    assert point == pytest.approx(data.mean()) and (lo, hi) == tuple(np.percentile(values, [2.5, 97.5]))


def test_every_method_is_read_against_the_stress_tuned_mpc_where_it_has_rows():
    from analysis.stress import shown

    rows = []
    for contender, p in (("mpc", 0.25), ("mpc_stress", 0.5), ("stress_a030_s0", 1.0)):
        for curve in ("clover", "square", "circle"):
            for seed in range(4):
                rows.append({"contender": contender, "flow.scale": 2.0, "curve": curve, "seed": seed,
                             "success": float(seed < 4 * p), "cte_mean": 1.0})
    df = pd.DataFrame(rows)
    got = table(df).set_index(["method", "curves"])
    assert got.loc[("stress_a030", "clover"), "d_tuned"] == 0.5
    assert got.loc[("mpc_stress", "clover"), "d_success"] == 0.25  # what the tuning gained, its "success - MPC"
    assert pd.isna(got.loc[("mpc_stress", "clover"), "d_tuned"]) and pd.isna(got.loc[("mpc", "clover"), "d_tuned"])
    assert "success - tuned MPC" in shown(table(df))
    assert "success - tuned MPC" not in shown(table(df[df.contender != "mpc_stress"]))


def test_the_methods_labels_and_order_are_conf_contenders(tmp_path):
    """The stress tables name and order their methods as conf/contender says; a method whose runs
    disagree, two methods in one place, or rows of a method with no contender are refused."""
    labels = method_labels()
    assert list(labels)[:3] == ["pid", "mpc", "mpc_measured"] and labels["stress_a030"] == "ResRL-MPC, stress training (a=0.30)"
    assert set(labels) == {method_of(f.stem) for f in (ROOT / "conf" / "contender").glob("*.yaml")}

    def contender(name, label, order):
        (tmp_path / f"{name}.yaml").write_text(f"contender:\n  name: {name}\n  about: x\n  label: {label}\n  order: {order}\n")

    contender("b", "B", 1)
    contender("a_s0", "A", 2)
    contender("a_s1", "A", 2)
    assert method_labels(tmp_path) == {"b": "B", "a": "A"}
    contender("a_s1", "A prime", 2)
    with pytest.raises(ValueError, match="the runs of method a share one"):
        method_labels(tmp_path)
    contender("a_s1", "A", 2)
    contender("c", "C", 1)
    with pytest.raises(ValueError, match="share order 1"):
        method_labels(tmp_path)
    rows = pd.DataFrame({"contender": ["mpc", "mystery_s0"], "flow.scale": 2.0, "curve": "clover", "seed": 0, "success": 1.0})
    with pytest.raises(ValueError, match="method 'mystery' of the rows has no contender in conf/contender"):
        table(rows)
