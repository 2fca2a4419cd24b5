"""The analysis reads run files only: tables with CIs and missing cells, and every figure."""

import os
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from analysis.collect import failed_jobs
from analysis.stats import bootstrap_ci, comparison, p_mean_better

ROOT = Path(__file__).resolve().parent.parent


def test_bootstrap_ci_brackets_the_mean():
    rng = np.random.default_rng(0)
    m, lo, hi = bootstrap_ci(np.array([0.0, 1.0] * 10), rng)
    assert lo < m == 0.5 < hi
    assert np.isnan(bootstrap_ci(np.array([]), rng)[0])


def test_p_mean_better():
    rng = np.random.default_rng(0)
    a = pd.DataFrame({"seed": range(20), "x": np.ones(20)})
    b = pd.DataFrame({"seed": range(20), "x": np.zeros(20)})
    assert p_mean_better(a, b, "x", True, rng) == 1.0
    assert p_mean_better(a, b, "x", False, rng) == 0.0
    assert p_mean_better(a, a, "x", True, rng) == 0.5


def sweep_rows(alpha, protocol, seed, success, rng):
    n = len(success)
    return pd.DataFrame({"controller": "resrl", "curve": "clover", "controller.alpha": alpha, "seed": range(n),
                         "policy.protocol": protocol, "policy.seed": seed, "policy.steps": 500000,
                         "policy.total_steps": 500000, "success": success,
                         "completion_time_s": np.where(np.asarray(success) == 1, rng.normal(25, 2, n), np.nan),
                         "cte_mean": rng.normal(1.2, 0.2, n), "progress": np.where(np.asarray(success) == 1, 1.0, 0.5)})


def test_alpha_sweep_table_pools_training_seeds_per_protocol_and_names_missing_alphas(tmp_path):
    from analysis import alpha_sweep

    rng = np.random.default_rng(0)
    df = pd.concat([sweep_rows(0.15, "fast", 0, [1, 1, 0, 1], rng), sweep_rows(0.15, "fast", 1, [1, 1, 1, 1], rng),
                    sweep_rows(0.15, "sac", 0, [1, 1, 1, 1], rng), sweep_rows(0.3, "fast", 0, [1, 0, 1, 1], rng)])
    base = sweep_rows(0.0, "-", 0, [1, 0, 1, 0], rng).assign(controller="mpc", contender="mpc")
    t = alpha_sweep.table(alpha_sweep.runs(df), base)
    assert [(round(a, 2), p, s) for a, p, s in zip(t.alpha, t.protocol, t.status)] == [
        (0.05, "-", "missing"), (0.15, "fast", "ok"), (0.15, "sac", "ok"), (0.3, "fast", "ok")]
    fast = t.iloc[1]
    assert fast.runs == 2 and fast.n == 8 and fast.success == 7 / 8
    assert fast.gain == pytest.approx(7 / 8 - 0.5)  # paired with the MPC on the same seeds
    ok = df[(df["controller.alpha"] == 0.15) & (df["policy.protocol"] == "fast") & (df.success == 1)]
    assert fast.time == pytest.approx(ok.completion_time_s.mean())  # over successes only
    assert fast.success_lo <= fast.success <= fast.success_hi
    shown = alpha_sweep.shown(t)
    assert list(shown.protocol) == ["-", "train=fast", "paper (train=sac)", "train=fast"]
    assert shown.success[0] == "missing" and shown["policy steps"][1] == "500k, 500k"
    assert shown["paper: success / time / CTE / progress"][0] == "0.10 / 19.87 / 0.951 / 0.299"


def test_a_failed_job_is_named_by_whatever_its_sweep_varied(tmp_path):
    job = tmp_path / "sweep" / "7_resrl_square"
    (job / ".hydra").mkdir(parents=True)
    (job / ".hydra" / "hydra.yaml").write_text("hydra:\n  runtime:\n    choices:\n      controller: resrl\n      curve: square\n")
    (job / ".hydra" / "overrides.yaml").write_text("- +contender=stress_a030_s1\n- flow.scale=2.0\n")
    (job / "error.txt").write_text("micropush: error: controller.policy='stress_a030_s1' is not allowed\n")
    failed = failed_jobs([tmp_path / "sweep"])
    assert failed.to_dict("records") == [{
        "job": "7_resrl_square", "controller": "resrl", "curve": "square",
        "overrides": "+contender=stress_a030_s1 flow.scale=2.0",
        "reason": "micropush: error: controller.policy='stress_a030_s1' is not allowed"}]
    # published, then read back as the same record
    failed.to_csv(tmp_path / "failed.csv", index=False)
    assert failed_jobs([tmp_path]).iloc[0].overrides == "+contender=stress_a030_s1 flow.scale=2.0"
    table = comparison(pd.DataFrame(columns=["curve", "controller"]), "resrl", ["resrl"], ["square"], failed)
    assert table.status.tolist() == ["failed"]


def test_a_cells_intervals_do_not_depend_on_the_other_cells():
    rng = np.random.default_rng(3)

    def episodes(controller, curve, alpha=0.15):
        return pd.DataFrame({"controller": controller, "curve": curve, "controller.alpha": alpha, "seed": range(20),
                             "success": 1, "completion_time_s": rng.normal(25, 2, 20),
                             "cte_mean": rng.normal(1.2, 0.2, 20), "progress": 1.0})

    mpc, resrl, pid = episodes("mpc", "clover"), episodes("resrl", "clover"), episodes("pid", "clover")
    both = comparison(pd.concat([mpc, resrl]), "resrl", ["mpc", "resrl"], ["clover"], failed_jobs([]))
    three = comparison(pd.concat([pid, mpc, resrl]), "resrl", ["pid", "mpc", "resrl"], ["clover"], failed_jobs([]))
    cols = ["time_succ_lo", "time_succ_hi", "cte_succ_lo", "p_cte_method_better"]
    assert both.iloc[0][cols].tolist() == three.iloc[1][cols].tolist()
    assert both.iloc[0].time_succ_lo != three.iloc[0].time_succ_lo  # cells do not share one stream either


def test_tables_and_figures_from_a_small_multirun(tmp_path):
    sweep = tmp_path / "sweep"
    cmd = [sys.executable, "-m", "micropush.run", "-m", "controller=pid,mpc", "curve=circle", "eval.episodes=2",
           "task.max_steps=120", "eval.progress=false", f"hydra.sweep.dir={sweep}"]
    assert subprocess.run(cmd, capture_output=True, text=True, cwd=ROOT, timeout=300).returncode == 0
    out = tmp_path / "tables"
    p = subprocess.run([sys.executable, "-m", "analysis.main_table", str(sweep), "--tables", str(out), "--method", "mpc",
                        "--curves", "circle,square"], capture_output=True, text=True, cwd=ROOT, timeout=300)
    assert p.returncode == 0, p.stderr
    md = (out / "comparison.md").read_text()
    assert "missing" in md  # square was never run: reported, not averaged away
    assert "ties count one half" in md and "mpc's mean success" in md  # the legend says what p_* means
    tex = (out / "comparison.tex").read_text()
    assert "\\toprule" in tex and "\\caption{" in tex and "time\\_succ" in tex and "95\\%" in tex  # compiles
    figs = tmp_path / "figs"
    p = subprocess.run([sys.executable, "-m", "analysis.main_table", str(sweep), "--figures", str(figs)],
                       capture_output=True, text=True, cwd=ROOT, timeout=300)
    assert p.returncode == 0, p.stderr
    for name in ("quantitative", "rollouts", "snapshot", "poiseuille"):
        assert (figs / f"{name}.png").exists() and (figs / f"{name}.pdf").exists()
    again = tmp_path / "figs_again"  # the same runs give the same bytes (seeded CIs, no PDF date)
    p = subprocess.run([sys.executable, "-m", "analysis.main_table", str(sweep), "--figures", str(again)],
                       capture_output=True, text=True, cwd=ROOT, timeout=300)
    assert p.returncode == 0, p.stderr
    for f in ("quantitative.png", "quantitative.pdf", "rollouts.pdf"):
        assert (figs / f).read_bytes() == (again / f).read_bytes(), f
    job = next(d for d in sweep.iterdir() if (d / "trace.parquet").exists())
    p = subprocess.run([sys.executable, "-m", "micropush.view", str(job), "--every", "20", "--save",  # make video
                        str(tmp_path / "ep.gif")], capture_output=True, text=True, cwd=ROOT, timeout=300,
                       env={**os.environ, "MPLBACKEND": "Agg"})
    assert p.returncode == 0, p.stderr
    assert (tmp_path / "ep.gif").stat().st_size > 10_000
    assert f"saving {tmp_path / 'ep.gif'}: done" in p.stderr  # the save shows its progress


RESULTS = ROOT / "analysis" / "results"


def redraw(stage: str, out: Path) -> list[str]:
    """What `make <stage>` runs (every study of analysis.studies, once each, in one process) on
    the committed results, into `out`; the names it wrote."""
    p = subprocess.run([sys.executable, "-m", "analysis", "all", stage, "--out", str(out)], capture_output=True,
                       text=True, cwd=ROOT, timeout=600)
    assert p.returncode == 0, (stage, p.stderr[-2000:])
    assert "not drawn" not in p.stdout, p.stdout  # every study's results are committed
    return sorted(f.name for f in out.iterdir())


def test_make_figures_redraws_the_committed_figures_from_the_committed_results(tmp_path):
    drawn = redraw("figures", tmp_path)
    assert {"quantitative.png", "rollouts.pdf", "snapshot.png", "poiseuille.pdf", "robustness.png",
            "generalisation.png", "curves.png"} <= set(drawn)
    assert drawn == sorted(f.name for f in (ROOT / "figures").iterdir())  # none missing, none left over
    for name in drawn:
        assert (tmp_path / name).read_bytes() == (ROOT / "figures" / name).read_bytes(), name


def test_make_tables_redraws_the_committed_tables_from_the_committed_results(tmp_path):
    written = redraw("tables", tmp_path)
    assert {"comparison.md", "alpha_sweep.tex", "robustness.md", "generalisation.tex"} <= set(written)
    assert written == sorted(f.name for f in (ROOT / "tables").iterdir())
    for name in written:
        assert (tmp_path / name).read_text() == (ROOT / "tables" / name).read_text(), name


def test_bootstrap_ci_is_the_2_5_and_97_5_percentiles_of_the_resampled_means():
    v = np.random.default_rng(5).normal(size=30)
    m, lo, hi = bootstrap_ci(v, np.random.default_rng(9), n_boot=2000)
    rng = np.random.default_rng(9)  # the same generator: the same resamples
    means = v[rng.integers(0, len(v), size=(2000, len(v)))].mean(axis=1)
    assert m == v.mean() and (lo, hi) == tuple(np.percentile(means, [2.5, 97.5]))


def test_every_study_is_declared_once_with_its_experiment_and_make_target():
    from omegaconf import OmegaConf

    from analysis.studies import STUDIES

    makefile = (ROOT / "Makefile").read_text().replace("\\\n", " ")
    targets = makefile.split("STUDIES := ")[1].splitlines()[0].split()
    # every study that runs anything runs through the one pattern rule, and no other target runs one
    assert sorted(t.replace("-", "_") for t in targets) == sorted(n for n, s in STUDIES.items() if s.runnable)
    assert not re.findall(r"micropush\.run .*experiment=", makefile)
    for name, study in STUDIES.items():
        assert all(n in STUDIES for n in study.needs), name
        if study.runs is not None:
            experiment = OmegaConf.load(ROOT / "conf" / "experiment" / f"{study.runs}.yaml")
            if study.sweep is not None:  # where it runs is where it publishes from
                assert experiment.hydra.sweep.dir == study.sweep, name
        if study.sweep is None:
            continue
        # its rows are drawn: by the tables or figures of the study it publishes into, or by one that needs them
        into = STUDIES[study.results or name]
        assert into.tables or into.figures or any(into.name in s.needs for s in STUDIES.values()), name


def test_the_analysis_cli_names_a_bad_study_or_stage_in_one_line():
    from analysis.studies import STUDIES

    p = subprocess.run([sys.executable, "-m", "analysis", "nope", "tables"], capture_output=True, text=True, cwd=ROOT)
    assert p.returncode == 2 and p.stderr.strip() == (
        "micropush: error: study 'nope' is not allowed: one of main_table, alpha_sweep, alpha_sweep_shipped, robustness, "
        "generalisation, stress_training, stress_eval, gating, learning_curve, mpc_tuning, pid_tuning, pid_observed_tuning, "
        "mpc_reference, "
        "perception, perception_optics, calibration_fit, calibration_recovery, calibration_mpc_tuning, calibration_pid_tuning, "
        "calibration_training, calibration, actuation_sweep, curves, all, list")
    p = subprocess.run([sys.executable, "-m", "analysis", "all", "run"], capture_output=True, text=True, cwd=ROOT)
    assert p.returncode == 2 and "'all' draws tables or figures" in p.stderr
    p = subprocess.run([sys.executable, "-m", "analysis", "list"], capture_output=True, text=True, cwd=ROOT)
    assert p.returncode == 0 and p.stdout.count("\n") == len(STUDIES) and "robustness" in p.stdout


def test_a_published_training_log_is_checked_against_its_manifest(tmp_path, capsys):
    """Training logs carry a manifest as the study files do: an edited eval.csv, or a log the
    manifest does not list, is refused in one line naming it."""
    import shutil

    from analysis.collect import read_published, write_training_manifest

    src = next(p.parent for p in sorted((ROOT / "analysis" / "results" / "stress_training").glob("*/manifest.json")))
    d = tmp_path / src.name
    shutil.copytree(src, d)
    assert len(read_published(d / "eval.csv")) > 0
    lines = (d / "eval.csv").read_text().splitlines()
    (d / "eval.csv").write_text("\n".join(lines[:-1]) + "\n")  # a row lost
    with pytest.raises(SystemExit):
        read_published(d / "eval.csv")
    assert "is not the file its manifest.json lists" in capsys.readouterr().err
    write_training_manifest(d, "stress_training")
    assert len(read_published(d / "eval.csv")) == len(lines) - 2
    shutil.copy(d / "eval.csv", d / "validation_extra.csv")
    with pytest.raises(SystemExit):
        read_published(d / "validation_extra.csv")
    assert "does not list it" in capsys.readouterr().err
