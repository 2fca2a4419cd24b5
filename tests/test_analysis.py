"""The analysis reads run files only: tables with CIs and missing cells, and every figure."""

import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd

from analysis.tables import alpha_sweep, bootstrap_ci, comparison, failed_jobs, fmt, paired_win_probability

ROOT = Path(__file__).resolve().parent.parent


def test_bootstrap_ci_brackets_the_mean():
    rng = np.random.default_rng(0)
    m, lo, hi = bootstrap_ci(np.array([0.0, 1.0] * 10), rng)
    assert lo < m == 0.5 < hi
    assert np.isnan(bootstrap_ci(np.array([]), rng)[0])


def test_paired_win_probability():
    rng = np.random.default_rng(0)
    a = pd.DataFrame({"seed": range(20), "x": np.ones(20)})
    b = pd.DataFrame({"seed": range(20), "x": np.zeros(20)})
    assert paired_win_probability(a, b, "x", True, rng) == 1.0
    assert paired_win_probability(a, b, "x", False, rng) == 0.0
    assert paired_win_probability(a, a, "x", True, rng) == 0.5


def test_alpha_sweep_table_reports_every_expected_alpha(tmp_path):
    episodes = pd.DataFrame({"controller": "resrl", "curve": "clover", "controller.alpha": 0.15, "seed": range(4),
                             "success": [1, 1, 0, 1], "completion_time_s": [20.0, 22.0, np.nan, 24.0],
                             "cte_mean": [1.0, 1.2, 3.0, 1.4], "progress": [1.0, 1.0, 0.4, 1.0]})
    # a job that failed leaves error.txt beside its .hydra files; the table names its alpha as failed
    job = tmp_path / "2_resrl_clover"
    (job / ".hydra").mkdir(parents=True)
    (job / ".hydra" / "hydra.yaml").write_text("hydra:\n  runtime:\n    choices:\n      controller: resrl\n      curve: clover\n")
    (job / ".hydra" / "config.yaml").write_text("controller:\n  alpha: 0.3\n")
    (job / "error.txt").write_text("Traceback ...")
    failed = failed_jobs([tmp_path])
    assert failed == {("resrl", "clover", 0.3)}
    table = alpha_sweep(episodes, [0.05, 0.15, 0.30], failed)
    assert list(table.alpha) == [0.05, 0.15, 0.30] and list(table.status) == ["missing", "ok", "failed"]
    row = table.iloc[1]
    assert row.n == 4 and row.success == 0.75 and row.time_succ == 22.0  # time over successes only
    shown = fmt(table)
    assert shown.success[0] == "missing" and shown.success[1].startswith("0.750 [") and shown.success[2] == "failed"


def test_a_cells_intervals_do_not_depend_on_the_other_cells():
    rng = np.random.default_rng(3)

    def episodes(controller, curve, alpha=0.15):
        return pd.DataFrame({"controller": controller, "curve": curve, "controller.alpha": alpha, "seed": range(20),
                             "success": 1, "completion_time_s": rng.normal(25, 2, 20),
                             "cte_mean": rng.normal(1.2, 0.2, 20), "progress": 1.0})

    mpc, resrl, pid = episodes("mpc", "clover"), episodes("resrl", "clover"), episodes("pid", "clover")
    both = comparison(pd.concat([mpc, resrl]), "resrl", ["mpc", "resrl"], ["clover"], set())
    three = comparison(pd.concat([pid, mpc, resrl]), "resrl", ["pid", "mpc", "resrl"], ["clover"], set())
    cols = ["time_succ_lo", "time_succ_hi", "cte_succ_lo", "p_cte_method_better"]
    assert both.iloc[0][cols].tolist() == three.iloc[1][cols].tolist()
    assert both.iloc[0].time_succ_lo != three.iloc[0].time_succ_lo  # cells do not share one stream either
    low = episodes("resrl", "clover", alpha=0.05)
    one = alpha_sweep(resrl, [0.05, 0.15], set())
    two = alpha_sweep(pd.concat([low, resrl]), [0.05, 0.15], set())
    assert one.iloc[1][["time_succ_lo", "cte_succ_hi"]].tolist() == two.iloc[1][["time_succ_lo", "cte_succ_hi"]].tolist()
    # the same episodes, the same intervals, in either table
    assert two.iloc[1][["time_succ_lo", "cte_succ_hi"]].tolist() == three.iloc[2][["time_succ_lo", "cte_succ_hi"]].tolist()


def test_tables_and_figures_from_a_small_multirun(tmp_path):
    sweep = tmp_path / "sweep"
    cmd = [sys.executable, "-m", "micropush.run", "-m", "controller=pid,mpc", "curve=circle", "eval.episodes=2",
           "task.max_steps=120", "eval.progress=false", f"hydra.sweep.dir={sweep}"]
    assert subprocess.run(cmd, capture_output=True, text=True, cwd=ROOT, timeout=300).returncode == 0
    out = tmp_path / "tables"
    p = subprocess.run([sys.executable, "-m", "analysis.tables", str(sweep), "--out", str(out), "--method", "mpc",
                        "--curves", "circle,square"], capture_output=True, text=True, cwd=ROOT, timeout=300)
    assert p.returncode == 0, p.stderr
    md = (out / "comparison.md").read_text()
    assert "missing" in md  # square was never run: reported, not averaged away
    assert "ties count one half" in md and "mpc's mean success" in md  # the legend says what p_* means
    tex = (out / "comparison.tex").read_text()
    assert "\\toprule" in tex and "\\caption{" in tex and "time\\_succ" in tex and "95\\%" in tex  # compiles
    figs = tmp_path / "figs"
    p = subprocess.run([sys.executable, "-m", "analysis.figures", "--runs", str(sweep), "--out", str(figs)],
                       capture_output=True, text=True, cwd=ROOT, timeout=300)
    assert p.returncode == 0, p.stderr
    for name in ("quantitative", "rollouts", "snapshot", "poiseuille"):
        assert (figs / f"{name}.png").exists() and (figs / f"{name}.pdf").exists()
    again = tmp_path / "figs_again"  # the same runs give the same bytes (seeded CIs, no PDF date)
    p = subprocess.run([sys.executable, "-m", "analysis.figures", "--runs", str(sweep), "--out", str(again)],
                       capture_output=True, text=True, cwd=ROOT, timeout=300)
    assert p.returncode == 0, p.stderr
    for f in ("quantitative.png", "quantitative.pdf", "rollouts.pdf"):
        assert (figs / f).read_bytes() == (again / f).read_bytes(), f
    job = next(d for d in sweep.iterdir() if (d / "trace.parquet").exists())
    p = subprocess.run([sys.executable, "-m", "analysis.video", str(job), "--every", "20", "--out", str(tmp_path / "ep.gif")],
                       capture_output=True, text=True, cwd=ROOT, timeout=300)
    assert p.returncode == 0, p.stderr
    assert (tmp_path / "ep.gif").stat().st_size > 10_000


RESULTS = ROOT / "analysis" / "results"


def test_make_figures_and_tables_redraw_the_committed_files_from_the_committed_results(tmp_path):
    """What `make figures` and `make tables` run, on the committed results, gives the committed bytes."""
    figs, tables = tmp_path / "figures", tmp_path / "tables"
    commands = [
        ["analysis.figures", "--runs", RESULTS / "main_table", "--train", RESULTS / "training", "--out", figs],
        ["analysis.tables", RESULTS / "main_table", "--sweep", RESULTS / "alpha_sweep", "--out", tables],
        ["analysis.robustness", RESULTS / "robustness", "--tables", tables, "--figures", figs],
        ["analysis.generalisation", RESULTS / "generalisation", "--tables", tables, "--figures", figs],
        ["analysis.curves_figure", "--out", figs],
    ]
    if (RESULTS / "stress_eval").exists():  # as make tables / figures: once the stress study has results
        commands.append(["analysis.stress", RESULTS / "stress_eval", "--training", RESULTS / "stress_training",
                         "--tables", tables, "--figures", figs])
    if (RESULTS / "learning_curve").exists():
        commands.append(["analysis.learning_curve", RESULTS / "learning_curve", "--base", RESULTS / "stress_eval",
                         "--tables", tables, "--figures", figs])
    for command in commands:
        p = subprocess.run([sys.executable, "-m", *map(str, command)], capture_output=True, text=True, cwd=ROOT,
                           timeout=300)
        assert p.returncode == 0, (command, p.stderr[-2000:])
    drawn = sorted(f.name for f in figs.iterdir())
    assert {"quantitative.png", "rollouts.pdf", "snapshot.png", "poiseuille.pdf", "robustness.png",
            "generalisation.png", "curves.png"} <= set(drawn)
    for name in drawn:
        assert (figs / name).read_bytes() == (ROOT / "figures" / name).read_bytes(), name
    written = sorted(f.name for f in tables.iterdir())
    assert {"comparison.md", "alpha_sweep.tex", "robustness.md", "generalisation.tex"} <= set(written)
    for name in written:
        assert (tables / name).read_text() == (ROOT / "tables" / name).read_text(), name


def test_bootstrap_ci_is_the_2_5_and_97_5_percentiles_of_the_resampled_means():
    v = np.random.default_rng(5).normal(size=30)
    m, lo, hi = bootstrap_ci(v, np.random.default_rng(9), n_boot=2000)
    rng = np.random.default_rng(9)  # the same generator: the same resamples
    means = v[rng.integers(0, len(v), size=(2000, len(v)))].mean(axis=1)
    assert m == v.mean() and (lo, hi) == tuple(np.percentile(means, [2.5, 97.5]))
