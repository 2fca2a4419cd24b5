"""No wrong result is recorded: a non-finite state is its own outcome, never a success; no run
overwrites another's directory; a resume keeps only what is verifiably this run's; a refused run
leaves its directory as it was; a diverged or interrupted training says so in one line."""

import json
import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from conftest import ctrl_c_delivered, make_sim, make_task

from micropush.config import make
from micropush.task.curves import circle
from micropush.task.pushing import FAILURE, INVALID, SUCCESS
from micropush.task.waypoints import WaypointTracker

ROOT = Path(__file__).resolve().parent.parent
ENV = {**os.environ, "PYTHONPATH": str(ROOT)}
SHORT = ["controller=pid", "curve=circle", "task.max_steps=150", "eval.progress=false"]


def cli(*args, cwd=ROOT, timeout=300):
    return subprocess.run([sys.executable, "-m", "micropush.run", *args], cwd=cwd, capture_output=True, text=True,
                          timeout=timeout, env=ENV)


def one_line(p) -> str:
    lines = [line for line in p.stderr.splitlines() if line.strip()]
    assert len(lines) == 1, p.stderr[-2000:]
    return lines[0]


# --------------------------------------------------------------------------- the finite-state guard
def test_a_nan_position_reaches_no_waypoint():
    tracker = WaypointTracker(circle(n_waypoints=20, radius=50.0), reach_radius=2.0)
    assert tracker.update((math.nan, math.nan)) == 0 and not tracker.done
    assert tracker.update(tracker.goal) == 1  # a finite position on the waypoint still reaches it


def test_a_non_finite_flow_ends_the_episode_as_invalid_never_success():
    flow = make("flow", "poiseuille")
    flow.scale = 1e308  # the flow's speed overflows: the bodies' positions become inf or NaN
    task = make_task(make_sim(flow=flow), circle(n_waypoints=140, radius=90.0))
    task.reset(np.random.default_rng(0))
    result = task.step(np.zeros(2))
    assert result.outcome == INVALID and result.terminated and task.invalid
    assert result.outcome not in (SUCCESS, FAILURE)


def test_a_non_finite_command_is_never_sent():
    task = make_task(make_sim(), circle(n_waypoints=140, radius=90.0))
    task.reset(np.random.default_rng(0))
    before = task.plant.robot_xy
    result = task.step(np.array([math.nan, 0.0]))
    assert result.outcome == INVALID and task.invalid == "command" and task.plant.robot_xy == before


def test_a_file_curve_of_tiny_coordinates_fitted_to_size_gives_finite_rows(tmp_path):
    (tmp_path / "tiny.csv").write_text("x,y\n0,0\n1e-300,0\n1e-300,1e-300\n")
    p = cli(*SHORT, "eval.episodes=2", "curve=file", f"curve.path={tmp_path / 'tiny.csv'}", "curve.fit=80",
            "curve.centre=true", f"hydra.run.dir={tmp_path / 'run'}")
    assert p.returncode == 0, p.stderr[-2000:]
    rows = pd.read_csv(tmp_path / "run" / "episodes.csv")
    assert set(rows.outcome) <= {"success", "failure", "truncated"} and rows.cte_mean.notna().all()


def test_an_invalid_episode_is_a_row_with_its_quantity_and_counts_as_failure(tmp_path):
    p = cli(*SHORT, "eval.episodes=1", "flow.scale=1e308", f"hydra.run.dir={tmp_path / 'run'}")
    assert p.returncode == 0, p.stderr[-2000:]
    row = pd.read_csv(tmp_path / "run" / "episodes.csv").iloc[0]
    assert row.outcome == "invalid" and row.success == 0 and row.steps == 1 and isinstance(row.invalid, str)
    from micropush.summary import summary_table

    assert summary_table(pd.read_csv(tmp_path / "run" / "episodes.csv"), ["controller"]).success.iloc[0] == 0


class NanAfter:
    """A PID that sends a command that is not finite at its `k`-th step (a broken controller)."""

    def __init__(self, k: int):
        self.pid, self.k = make("controller", "pid"), k

    def __getattr__(self, name):
        return getattr(self.pid, name)

    def reset(self, rng):
        self.n = 0
        self.pid.reset(rng)

    def act(self, obs):
        self.n += 1
        u = self.pid.act(obs)
        return np.array([math.nan, 0.0]) if self.n == self.k else u


def test_an_invalid_episode_is_traced_truthfully_and_recorded_up_to_it(tmp_path):
    """The trace of an episode whose 5th command is NaN: its last row marked invalid, one step and
    one frame on from the last (not a copy of it); micropush.record then writes every seed, that
    seed's steps before its invalid one, and says so; the viewer draws it."""
    from micropush.rollout import run_episode

    task = make_task(make_sim(), circle(n_waypoints=140, radius=90.0))
    row, trace = run_episode(task, NanAfter(5), seed=0)
    assert row["outcome"] == INVALID and row["invalid"] == "command"
    assert list(trace["invalid"]) == [0, 0, 0, 0, 1] and list(trace["step"]) == [1, 2, 3, 4, 5]
    assert (np.diff(trace["t"]) > 0).all()
    run = tmp_path / "run"
    p = cli(*SHORT, "eval.episodes=2", "task.max_steps=20", "eval.trace=true", f"hydra.run.dir={run}")
    assert p.returncode == 0, p.stderr[-2000:]
    tr = pd.read_parquet(run / "trace.parquet")
    assert "invalid" in tr and not tr.invalid.any()
    last = tr.index[tr.seed == 1][-1]  # seed 1 ends as an invalid episode would
    tr.loc[last, ["invalid", "cte", "robot_x", "cell_x"]] = [1, np.nan, np.nan, np.nan]
    tr.to_parquet(run / "trace.parquet", index=False)
    p = subprocess.run([sys.executable, "-m", "micropush.record", str(run)], capture_output=True, text=True, cwd=ROOT,
                       timeout=120)
    assert p.returncode == 0, p.stderr
    assert "seed 1: its episode ended invalid" in p.stdout and "wrote 2 recording(s)" in p.stdout
    assert len(pd.read_parquet(run / "recordings" / "seed_0001.parquet")) == int((tr.seed == 1).sum()) - 1
    p = subprocess.run([sys.executable, "-m", "micropush.view", str(run), "--seed", "1", "--save", str(tmp_path / "s.png")],
                       capture_output=True, text=True, cwd=ROOT, timeout=300)
    assert p.returncode == 0, p.stderr[-2000:]


# --------------------------------------------------------------------------- one run, one directory
def test_two_runs_started_together_keep_both_results(tmp_path):
    procs = [subprocess.Popen([sys.executable, "-m", "micropush.run", *SHORT, "eval.episodes=3"], cwd=tmp_path,
                              env=ENV, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True) for _ in range(2)]
    for proc in procs:
        _, err = proc.communicate(timeout=300)
        assert proc.returncode == 0, err[-2000:]
    files = sorted((tmp_path / "runs").glob("*/episodes.csv"))
    assert len(files) == 2 and all(len(pd.read_csv(f)) == 3 for f in files)


def test_a_second_run_into_a_directory_in_use_is_refused_and_the_first_keeps_its_rows(tmp_path):
    out = tmp_path / "shared"
    first = subprocess.Popen([sys.executable, "-m", "micropush.run", *SHORT, "eval.episodes=20",
                              f"hydra.run.dir={out}"], cwd=ROOT, env=ENV, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                             text=True)
    deadline = time.time() + 120
    while not (out / "status.json").exists() and time.time() < deadline:
        time.sleep(0.01)
    first.send_signal(signal.SIGSTOP)  # held mid-run, its lock with it, while the second one starts
    try:
        second = cli(*SHORT, "eval.episodes=4", f"hydra.run.dir={out}")
    finally:
        first.send_signal(signal.SIGCONT)
    _, err = first.communicate(timeout=600)
    assert first.returncode == 0, err[-2000:]
    assert second.returncode == 2 and "another run is using it" in one_line(second)
    assert len(pd.read_csv(out / "episodes.csv")) == 20


# --------------------------------------------------------------------------- resume that verifies
def test_resume_refuses_a_truncated_result_and_leaves_the_directory_as_it_was(tmp_path):
    out = tmp_path / "run"
    args = [*SHORT, "eval.episodes=3", f"hydra.run.dir={out}"]
    assert cli(*args).returncode == 0
    csv = out / "episodes.csv"
    csv.write_text("".join(csv.read_text().splitlines(keepends=True)[:2]))  # the header and one row
    before = {p: p.read_bytes() for p in out.rglob("*") if p.is_file()}
    p = cli(*args, "eval.resume=true")
    assert p.returncode == 2 and str(csv) in one_line(p)
    assert {p: p.read_bytes() for p in out.rglob("*") if p.is_file()} == before  # .hydra/ included


def test_resume_without_a_status_refuses_another_configs_store(tmp_path):
    out = tmp_path / "run"
    assert cli(*SHORT, "eval.episodes=2", f"hydra.run.dir={out}").returncode == 0
    # a store left by another config, its status lost
    (out / "status.json").unlink()
    (out / ".progress").mkdir()
    (out / ".progress" / "key").write_text("0123456789abcdef\n")
    (out / ".progress" / "rows.jsonl").write_text(json.dumps({"seed": 0, "success": 1}) + "\n")
    p = cli(*SHORT, "eval.episodes=2", "eval.resume=true", f"hydra.run.dir={out}")
    assert p.returncode == 2 and ".progress" in one_line(p)


def test_another_config_refused_on_resume_keeps_the_recorded_config(tmp_path):
    out = tmp_path / "run"
    assert cli(*SHORT, "eval.episodes=2", f"hydra.run.dir={out}").returncode == 0
    record = (out / ".hydra" / "config.yaml").read_bytes()
    p = cli(*SHORT, "eval.episodes=2", "controller.kp=3", "eval.resume=true", f"hydra.run.dir={out}")
    assert p.returncode == 2 and "another config" in one_line(p)
    assert (out / ".hydra" / "config.yaml").read_bytes() == record


def test_a_resume_may_change_the_workers_and_progress_and_keeps_the_bytes(tmp_path):
    out = tmp_path / "run"
    assert cli(*SHORT, "eval.episodes=2", f"hydra.run.dir={out}").returncode == 0
    before = (out / "episodes.csv").read_bytes()
    p = cli(*SHORT, "eval.episodes=2", "eval.workers=2", "eval.progress=true", "eval.resume=true",
            f"hydra.run.dir={out}")
    assert p.returncode == 0 and "complete already" in p.stdout, p.stderr[-2000:]
    assert (out / "episodes.csv").read_bytes() == before


# --------------------------------------------------------------------------- training refusals
TRAIN = ["mode=train", "controller=resrl", "controller.alpha=0.3", "train=smoke", "train.progress=false"]


def test_a_diverged_training_is_one_line(tmp_path):
    p = cli(*TRAIN, "train.lr=1e300", f"train.dir={tmp_path / 'train'}", f"hydra.run.dir={tmp_path / 'run'}")
    assert p.returncode == 2 and "diverged" in one_line(p) and "train.lr" in one_line(p)


def test_ctrl_c_during_a_training_is_one_line_and_exit_130(tmp_path):
    train = tmp_path / "train"
    proc = subprocess.Popen([sys.executable, "-m", "micropush.run", *TRAIN, "train.total_steps=100000",
                             f"train.dir={train}", f"hydra.run.dir={tmp_path / 'run'}"], cwd=ROOT, env=ENV,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, preexec_fn=ctrl_c_delivered)
    deadline = time.time() + 300
    while not (train / "checkpoint").exists() and time.time() < deadline:
        time.sleep(0.1)
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=300)
    lines = [line for line in err.splitlines() if line.strip() and "torchrl" not in line]
    assert proc.returncode == 130, err[-2000:]
    assert len(lines) == 1 and lines[0].startswith("micropush: interrupted: ") and "train.resume=true" in lines[0], err


def test_the_shipped_residual_still_runs_on_its_nominal(tmp_path):
    # the shipped alpha = 0.15 policy was trained on the paper-flow MPC: its default nominal
    p = cli("curve=circle", "eval.episodes=1", "task.max_steps=30", "eval.progress=false", f"hydra.run.dir={tmp_path / 'r'}")
    assert p.returncode == 0, p.stderr[-2000:]


# --------------------------------------------------------------------------- every input bounded
def schema_fields():
    import dataclasses

    import micropush.schema as schemas

    for name in dir(schemas):
        cls = getattr(schemas, name)
        if isinstance(cls, type) and dataclasses.is_dataclass(cls) and name.endswith("Schema"):
            for f in dataclasses.fields(cls):
                yield f"{name}.{f.name}", f


def test_every_integer_field_of_every_schema_has_an_upper_bound():
    """An integer sizes an allocation or a loop (steps, waypoints, layers, seeds, workers): each has
    a bound above. A float allocates and loops nothing; a huge one is checked finite by the schema,
    and one that makes the plant non-finite ends its episode as invalid (tests above)."""
    unbounded = []
    for key, f in schema_fields():
        meta, kind = f.metadata, str(f.type)
        if "int" in kind and not (meta.get("le") is not None or meta.get("lt") is not None or meta.get("choices")):
            unbounded.append(key)
    assert not unbounded, unbounded


def test_every_number_of_the_rig_tools_has_an_upper_bound():
    """The rig-side entry points: every numeric field of the sensing, serve, rig and calibration
    schemas (floats too: their renderers, filters and searches overflow or allocate on a huge
    one), and every numeric option of `micropush.track` and `micropush.magscope` (their BOUNDS),
    is bounded above."""
    import argparse

    from micropush import magscope, track

    rig = ("MicroscopeSchema", "CameraSensingSchema", "ServeSchema", "RigSchema", "SearchSchema", "ActuationSchema",
           "CalibrationSchema")
    unbounded = []
    for key, f in schema_fields():
        meta, kind = f.metadata, str(f.type)
        if key.split(".")[0] in rig and ("int" in kind or "float" in kind) and "List" not in kind:
            if not (meta.get("le") is not None or meta.get("lt") is not None or meta.get("choices")):
                unbounded.append(key)
    assert not unbounded, unbounded
    # the options each CLI checks by hand beside its BOUNDS table (a fraction, a sheet number, a
    # point, a seed), each with its own range in its check
    checked = {"robot_depth", "cell_depth", "origin", "start", "robot", "cell", "seed"}
    for module in (track, magscope):
        p = module.parser()
        subs = [a for a in p._actions if isinstance(a, argparse._SubParsersAction)]
        actions = list(p._actions) + [x for s in subs for sp in s.choices.values() for x in sp._actions]
        numeric = {a.dest for a in actions if a.type in (int, float)}
        assert numeric and numeric <= set(module.BOUNDS) | checked, (module.__name__, sorted(numeric - set(module.BOUNDS) - checked))


def test_a_policy_shape_record_is_checked_before_anything_is_allocated(tmp_path):
    import torch

    from micropush.control.policy_file import PolicyFileError, load_policy, resolve_policy

    blob = torch.load(resolve_policy("resrl_clover_a015_s0"), weights_only=True)
    blob["hidden"] = [100_000, 100_000]  # 1e10 weights, were it built
    torch.save(blob, tmp_path / "policy.pt")
    with pytest.raises(PolicyFileError, match="shape record"):
        load_policy(tmp_path / "policy.pt")


# --------------------------------------------------------------------------- the analysis refuses bad input
def test_a_truncated_published_results_file_is_refused_in_one_line_naming_it(tmp_path, capsys):
    import shutil

    from analysis.collect import collect

    study = tmp_path / "main_table"
    shutil.copytree(ROOT / "analysis" / "results" / "main_table", study)
    csv = study / "episodes.csv"
    assert len(collect(study)) == 240  # as published, its manifest agrees
    csv.write_text("".join(csv.read_text().splitlines(keepends=True)[:100]))
    with pytest.raises(SystemExit) as e:
        collect(study)
    err = capsys.readouterr().err.strip().splitlines()
    assert e.value.code == 2 and len(err) == 1 and str(csv) in err[0] and err[0].startswith("micropush: error: ")
    csv.write_bytes(b"\x00\x01 not a table")
    with pytest.raises(SystemExit):
        collect(study)


def test_help_lists_the_groups_a_user_picks_first_and_no_internal_schema_group():
    p = cli("--help")
    assert p.returncode == 0, p.stderr[-2000:]
    out = p.stdout
    assert "schema/" not in out
    assert out.index("controller: ") < out.index("controller/nominal: ") < out.index("variant: ") < out.index("contender: ")


def test_the_gymnasium_environment_refuses_unknown_keys_as_the_command_line_does():
    from micropush.learn.gym_env import make

    for bad, named in ((["+evall.episodes=5"], "evall is not allowed"), (["+simulator.massive=2"], "simulator.massive")):
        with pytest.raises(ValueError) as e:
            make(overrides=bad)
        assert named in str(e.value) and "\n" not in str(e.value)
