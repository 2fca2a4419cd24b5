"""Training end to end: a smoke run, the refusal to overwrite, and kill-and-resume."""

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pandas as pd
import pytest
import torch
from conftest import make_controller, make_sim, make_task

from micropush.config import make
from micropush.control.policy_file import load_policy, policy_columns
from micropush.rollout import run_episode

ROOT = Path(__file__).resolve().parent.parent
METRICS = ["step", "episodes", "updates", "val_return", "val_success", "val_success_diff", "val_cte", "val_cte_diff",
           "val_cte_diff_lo", "val_cte_diff_hi", "loss_qvalue", "alpha"]


def cmd(out, *extra):
    return [sys.executable, "-m", "micropush.run", "mode=train", "controller=resrl", "train=smoke",
            "task.max_steps=250", "train.progress=false", f"train.dir={out}", f"hydra.run.dir={out}/hydra", *extra]


def test_smoke_training_writes_a_loadable_policy(tmp_path):
    out = tmp_path / "smoke"
    p = subprocess.run(cmd(out, "train.final_eval=true", "eval.episodes=2"), capture_output=True, text=True,
                       cwd=ROOT, timeout=600)
    assert p.returncode == 0, p.stderr[-3000:]
    episodes = pd.read_csv(out / "hydra" / "episodes.csv")  # the trained policy on the test seeds
    assert list(episodes.seed) == [0, 1] and set(episodes.controller) == {"resrl"}
    assert episodes["controller.policy"].iloc[0].endswith("policy.pt")
    log = pd.read_csv(out / "eval.csv")
    assert list(log.step) == [100, 200, 300]
    ref = pd.read_csv(out / "validation_reference.csv")  # the MPC alone on the validation's episodes
    assert list(ref.seed) == [1000, 1001] and set(ref.cell) == {"clover_1"}
    val = pd.read_csv(out / "validation.csv")  # the policy's, at each validation, on the same episodes
    assert list(val.step) == [100, 100, 200, 200, 300, 300] and list(val.seed) == [1000, 1001] * 3
    assert log.val_cte_mpc.eq(ref.cte.mean()).all() and log.val_pairs.eq(2).all()
    assert log.val_cte_diff.tolist() == pytest.approx((val.groupby("step").cte.mean() - ref.cte.mean()).tolist())
    # every validation keeps its policy, with a sidecar saying at which step
    snaps = sorted((out / "snapshots").glob("*.pt"))
    assert [p.name for p in snaps] == ["step_0000100.pt", "step_0000200.pt", "step_0000300.pt"]
    assert json.loads(snaps[0].with_suffix(".json").read_text())["steps"] == 100
    obs300 = torch.randn(20, 16, dtype=torch.float64)
    assert not torch.equal(load_policy(snaps[0])(obs300), load_policy(snaps[2])(obs300))
    assert (out / "policy.json").exists() and (out / "checkpoint" / "state.pt").exists()
    sidecar = json.loads((out / "policy.json").read_text())
    assert sidecar["config"]["controller"]["policy"] is None  # not the composed default: a training reads none
    test_eval = sidecar["test_eval"]
    assert test_eval["seeds"] == [0, 1] and test_eval["n"] == 2 and 0.0 <= test_eval["progress"] <= 1.0
    ctl = make_controller("resrl", mpc=make_controller("mpc"), alpha=0.15, policy=str(out / "policy.pt"))
    task = make_task(make_sim(flow=make("flow", "poiseuille")), make("curve", "clover"), max_steps=100)
    row, _ = run_episode(task, ctl, seed=0, trace=False)
    assert row["steps"] > 0

    # the checkpoint's export is the finished run's policy (the last checkpoint is at the last step)
    snap = tmp_path / "snap.pt"
    p = subprocess.run([sys.executable, "-m", "micropush.learn.export", str(out), "--out", str(snap)],
                       capture_output=True, text=True, cwd=ROOT, timeout=300)
    assert p.returncode == 0 and "step 300" in p.stdout, p.stderr[-2000:]
    obs = torch.randn(50, 16, dtype=torch.float64) * 3
    assert torch.equal(load_policy(snap)(obs), load_policy(out / "policy.pt")(obs))
    exported = json.loads(snap.with_suffix(".json").read_text())
    assert exported["last_eval"]["step"] == 300
    # the training's config travels with the snapshot, so its result rows say of how many steps
    assert exported["config"] == sidecar["config"] and exported["commit"] == sidecar["commit"]
    assert policy_columns(str(snap))["policy.total_steps"] == sidecar["config"]["train"]["total_steps"]

    again = subprocess.run(cmd(out), capture_output=True, text=True, cwd=ROOT, timeout=600)
    assert again.returncode != 0 and "already holds a checkpoint" in again.stderr

    # rerunning the finished run only exports and evaluates: no new segment, the training's commit
    # and command stay on top, the rerun's go to exported_by
    trained = json.loads((out / "policy.json").read_text())
    p = subprocess.run(cmd(out, "train.resume=true", "train.final_eval=true", "eval.episodes=1"),
                       capture_output=True, text=True, cwd=ROOT, timeout=600)
    assert p.returncode == 0, p.stderr[-3000:]
    rerun = json.loads((out / "policy.json").read_text())
    assert rerun["segments"] == trained["segments"] and len(rerun["segments"]) == 1
    assert rerun["commit"] == trained["segments"][0]["commit"] and "eval.episodes=2" in rerun["command"]
    assert "eval.episodes=1" in rerun["exported_by"]["command"] and rerun["test_eval"]["n"] == 1


def test_kill_and_resume_loses_and_duplicates_nothing(tmp_path):
    steps = ["train.total_steps=600"]
    ref = tmp_path / "uninterrupted"
    p = subprocess.run(cmd(ref, *steps), capture_output=True, text=True, cwd=ROOT, timeout=900)
    assert p.returncode == 0, p.stderr[-3000:]

    out = tmp_path / "killed"
    proc = subprocess.Popen(cmd(out, *steps), cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.time() + 600
    while time.time() < deadline:
        log = out / "eval.csv"
        if (out / "checkpoint" / "state.pt").exists() and log.exists() and len(pd.read_csv(log)) >= 2:
            break
        time.sleep(0.05)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    # what a kill leaves: the policy of the last checkpoint, its sidecar saying how far it got
    partial = json.loads((out / "policy.json").read_text())
    assert partial["steps"] < 600, "the run finished before it could be killed"
    # (the kill may land between a checkpoint and its export: then it is the one before)
    assert 100 <= partial["steps"] <= torch.load(out / "checkpoint" / "state.pt", weights_only=False)["step"]
    load_policy(out / "policy.pt")
    killed_at = len(pd.read_csv(out / "eval.csv"))
    assert 2 <= killed_at < 6

    p = subprocess.run(cmd(out, *steps, "train.resume=true"), capture_output=True, text=True, cwd=ROOT, timeout=900)
    assert p.returncode == 0, p.stderr[-3000:]
    resumed, full = pd.read_csv(out / "eval.csv"), pd.read_csv(ref / "eval.csv")
    assert list(resumed.step) == [100, 200, 300, 400, 500, 600]
    # a resumed run replays the uninterrupted one exactly, its validation episodes included
    pd.testing.assert_frame_equal(resumed[METRICS], full[METRICS])
    pd.testing.assert_frame_equal(pd.read_csv(out / "validation.csv"), pd.read_csv(ref / "validation.csv"))
    # the sidecar records both segments and the wall time of all 600 steps
    sidecar = json.loads((out / "policy.json").read_text())
    assert [s["from_step"] for s in sidecar["segments"]][0] == 0 and len(sidecar["segments"]) == 2
    # the kill can land between the eval row of step 200 and its checkpoint: then it resumes from 100
    assert sidecar["segments"][1]["from_step"] in (100, 200, 300, 400, 500)
    assert sidecar["wall_s"] > 0 and sidecar["cpu_s"] > 0 and sidecar["steps"] == 600


def test_a_second_training_in_the_same_directory_is_refused(tmp_path):
    from micropush.learn.checkpoint import exclusive

    out = tmp_path / "busy"
    with exclusive(out):  # as a running training holds it
        p = subprocess.run(cmd(out), capture_output=True, text=True, cwd=ROOT, timeout=300)
    assert p.returncode != 0
    lines = [line for line in p.stderr.splitlines() if line.strip()]
    assert len(lines) == 1 and "is in use by another training" in lines[0] and f"pid {os.getpid()}" in lines[0], p.stderr
    assert not (out / "checkpoint").exists() and not (out / "eval.csv").exists()
    # the lock goes with its holder: the same command now runs
    p = subprocess.run(cmd(out, "train.total_steps=120", "train.learning_starts=100"), capture_output=True, text=True,
                       cwd=ROOT, timeout=600)
    assert p.returncode == 0, p.stderr[-3000:]


def test_a_checkpoint_of_another_format_is_refused_in_one_line_on_resume(tmp_path):
    out = tmp_path / "old"
    (out / "checkpoint").mkdir(parents=True)
    torch.save({"step": 100, "episodes": 1}, out / "checkpoint" / "state.pt")  # no format record
    p = subprocess.run(cmd(out, "train.resume=true"), cwd=ROOT, capture_output=True, text=True, timeout=300)
    lines = [line for line in p.stderr.splitlines() if line.strip()]
    assert p.returncode == 2 and len(lines) == 1, p.stderr[-2000:]
    assert "holds a checkpoint of format None" in lines[0] and "start the training afresh" in lines[0], lines[0]
