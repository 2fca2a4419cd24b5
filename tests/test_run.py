"""End-to-end runs of `python -m micropush.run`: files, determinism, workers, a real multirun."""

import subprocess
import sys
from pathlib import Path

import pandas as pd

ROOT = Path(__file__).resolve().parent.parent
SHORT = ["eval.episodes=2", "task.max_steps=150", "eval.progress=false"]


def run(tmp_path, *args, name="run"):
    flags = [a for a in args if a.startswith("-")]  # -m must precede the overrides
    overrides = [a for a in args if not a.startswith("-")]
    cmd = [sys.executable, "-m", "micropush.run", *flags, *SHORT, *overrides,
           f"hydra.run.dir={tmp_path}/{name}", f"hydra.sweep.dir={tmp_path}/{name}"]
    p = subprocess.run(cmd, capture_output=True, text=True, cwd=ROOT, timeout=300)
    assert p.returncode == 0, p.stderr[-3000:]
    return p, tmp_path / name


def test_end_to_end_eval_writes_tidy_files(tmp_path):
    p, out = run(tmp_path, "controller=pid", "curve=circle")
    ep = pd.read_csv(out / "episodes.csv")
    assert len(ep) == 2 and list(ep.seed) == [0, 1]
    for col in ("controller", "curve", "flow", "simulator.v_max", "controller.kp", "flow.tau",
                "outcome", "success", "completion_time_s", "cte_mean", "cte_max", "progress",
                "command_variation", "contact_fraction"):
        assert col in ep.columns, col
    assert set(ep.controller) == {"pid"} and set(ep.curve) == {"circle"}
    tr = pd.read_parquet(out / "trace.parquet")
    for col in ("t", "robot_x", "cell_y", "waypoint", "cte", "contact", "u_x", "u_nom_y", "flow_speed", "seed"):
        assert col in tr.columns
    assert len(tr) == ep.steps.sum()
    assert "success" in p.stdout and "episodes.csv" in p.stdout  # the summary table


def test_same_seed_same_numbers_and_workers_match_serial(tmp_path):
    _, a = run(tmp_path, name="a")
    _, b = run(tmp_path, name="b")
    _, c = run(tmp_path, "eval.workers=2", name="c")
    ea, eb, ec = (pd.read_csv(d / "episodes.csv") for d in (a, b, c))
    metrics = ["outcome", "steps", "cte_mean", "cte_max", "progress", "command_variation", "contact_fraction"]
    pd.testing.assert_frame_equal(ea, eb)
    pd.testing.assert_frame_equal(ea[metrics], ec[metrics])
    pd.testing.assert_frame_equal(pd.read_parquet(a / "trace.parquet"), pd.read_parquet(c / "trace.parquet"))


def test_real_two_job_multirun(tmp_path):
    p, out = run(tmp_path, "-m", "curve=circle,square", name="sweep")
    files = sorted(out.rglob("episodes.csv"))
    assert len(files) == 2
    curves = {pd.read_csv(f).curve.iloc[0] for f in files}
    assert curves == {"circle", "square"}
    # the sweep's own lines: what it will run, each finished job, the summary; no ledger left behind
    assert f"micropush: sweep: 2 jobs into {out}" in p.stderr
    assert "micropush: sweep: 2 of 2 jobs done, 0 failed" in p.stderr
    assert "micropush: sweep done: 2 of 2 jobs succeeded, 0 failed" in p.stderr
    assert not (out / ".jobs.jsonl").exists()


def test_the_sweep_progress_line_counts_jobs_and_estimates_what_is_left(tmp_path):
    from micropush.sweep_report import progress_line, read_ledger

    ledger = tmp_path / "jobs.jsonl"
    ledger.write_text('{"num": 0, "status": "COMPLETED"}\n{"num": 2, "status": "FAILED"}\n{"num": 1, "sta')
    assert read_ledger(ledger) == (2, 1)  # a record still being written is not counted
    assert progress_line(2, 1, 8, 120.0) == ("micropush: sweep: 2 of 8 jobs done, 1 failed, 2.0 min elapsed, "
                                             "about 6.0 min left")
    assert progress_line(8, 0, 8, 60.0) == "micropush: sweep: 8 of 8 jobs done, 0 failed, 1.0 min elapsed"
    assert progress_line(1, 0, None, 30.0) == "micropush: sweep: 1 jobs done, 0 failed, 0.5 min elapsed"


def test_mpc_run_reports_fallbacks_in_episodes_csv(tmp_path):
    _, out = run(tmp_path, "controller=mpc", "controller.solver_max_iter=1", "task.max_steps=60", "eval.episodes=1")
    ep = pd.read_csv(out / "episodes.csv")
    assert ep.fallbacks.iloc[0] == ep.steps.iloc[0] == 60
    assert ep["controller.solver_max_iter"].iloc[0] == 1


def test_a_failed_job_leaves_the_other_results_and_its_reason(tmp_path):
    from micropush.control.policy_file import ResidualPolicy, save_policy
    from micropush.control.residual import OBS_DIM

    good = save_policy(ResidualPolicy(OBS_DIM, 2, [8]), tmp_path / "good.pt")
    missing = tmp_path / "missing.pt"
    out = tmp_path / "sweep"
    cmd = [sys.executable, "-m", "micropush.run", "-m", "controller=resrl", f"controller.policy={good},{missing}",
           "controller.unrecorded_policy=true",
           "eval.episodes=1", "task.max_steps=50", "eval.progress=false", f"hydra.sweep.dir={out}"]
    p = subprocess.run(cmd, capture_output=True, text=True, cwd=ROOT, timeout=300)
    assert p.returncode != 0  # the sweep reports its failed job
    assert "micropush: sweep: 2 of 2 jobs done, 1 failed" in p.stderr
    jobs = sorted(p for p in out.iterdir() if p.is_dir())
    assert len(jobs) == 2
    assert (jobs[0] / "episodes.csv").exists() and not (jobs[0] / "error.txt").exists()
    assert not (jobs[1] / "episodes.csv").exists()
    assert "missing.pt" in (jobs[1] / "error.txt").read_text()


def test_stress_eval_multirun_keeps_the_baseline_when_a_policy_is_not_shipped(tmp_path):
    """The real experiment=stress_eval, cut to two contenders, one curve, one episode: a contender
    of the user's own (a config group file on hydra.searchpath) names a policy that is not shipped;
    its job fails in one line, the PID's rows arrive with the contender column."""
    plugin = tmp_path / "conf" / "contender"
    plugin.mkdir(parents=True)
    (plugin / "stress_lost_s1.yaml").write_text(
        "# @package _global_\ndefaults:\n  - /variant: a030_s2\n  - override /controller: resrl\n"
        "controller:\n  policy: stress_lost_s1\n")
    out = tmp_path / "sweep"
    cmd = [sys.executable, "-m", "micropush.run", "experiment=stress_eval", "+contender=pid,stress_lost_s1",
           "stress=flow_scale_2", "curve=clover", "eval.episodes=1", "task.max_steps=50", f"hydra.sweep.dir={out}",
           f"hydra.searchpath=[file://{tmp_path / 'conf'}]"]
    p = subprocess.run(cmd, capture_output=True, text=True, cwd=ROOT, timeout=300)
    assert p.returncode != 0
    pid = pd.read_csv(out / "pid_flow_scale_2_clover" / "episodes.csv")
    assert list(pid.contender) == ["pid"] and list(pid["flow.scale"]) == [2.0]
    error = (out / "stress_lost_s1_flow_scale_2_clover" / "error.txt").read_text()
    assert "controller.policy='stress_lost_s1' is not allowed: no shipped policy" in error
    assert len(error.strip().splitlines()) == 1
