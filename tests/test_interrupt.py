"""An interrupted evaluation keeps what it finished, and the same command resumed completes it
with the bytes of an uninterrupted run; a complete run is kept by a resumed rerun."""

import json
import signal
import subprocess
import sys
import time
from pathlib import Path

import pandas as pd
import pytest
from conftest import ctrl_c_delivered

ROOT = Path(__file__).resolve().parent.parent
ARGS = ["controller=mpc", "curve=circle", "eval.episodes=6", "eval.progress=false"]


def run(out, *extra):
    return [sys.executable, "-m", "micropush.run", *ARGS, f"hydra.run.dir={out}", *extra]


def finished(out: Path) -> int:
    rows = out / ".progress" / "rows.jsonl"
    return len(rows.read_text().splitlines()) if rows.exists() else 0


@pytest.mark.parametrize("sig, workers", [(signal.SIGINT, 1), (signal.SIGTERM, 2)])
def test_an_interrupted_evaluation_keeps_its_episodes_and_resumes_to_the_same_bytes(tmp_path, sig, workers):
    extra = [f"eval.workers={workers}"]
    full = tmp_path / "full"
    p = subprocess.run(run(full, *extra), cwd=ROOT, capture_output=True, text=True, timeout=600)
    assert p.returncode == 0, p.stderr[-2000:]

    out = tmp_path / "cut"
    proc = subprocess.Popen(run(out, *extra), cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            preexec_fn=ctrl_c_delivered)
    deadline = time.time() + 300
    while finished(out) < 2 and time.time() < deadline:
        time.sleep(0.05)
    proc.send_signal(sig)
    _, err = proc.communicate(timeout=300)
    lines = [line for line in err.splitlines() if line.strip()]
    assert proc.returncode == 130, err[-2000:]
    assert len(lines) == 1 and lines[0].startswith("micropush: interrupted: kept "), err[-2000:]
    status = json.loads((out / "status.json").read_text())
    kept = pd.read_csv(out / "episodes.csv")
    assert status["complete"] is False and status["of"] == 6 and 2 <= status["done"] == len(kept) < 6
    assert not (out / "error.txt").exists()
    from analysis.collect import collect

    assert set(collect(tmp_path).run_dir) == {str(full)}  # the analysis leaves the incomplete run out

    p = subprocess.run(run(out, *extra, "eval.resume=true"), cwd=ROOT, capture_output=True, text=True, timeout=600)
    assert p.returncode == 0, p.stderr[-2000:]
    assert (out / "episodes.csv").read_bytes() == (full / "episodes.csv").read_bytes()
    pd.testing.assert_frame_equal(pd.read_parquet(out / "trace.parquet"), pd.read_parquet(full / "trace.parquet"))
    assert json.loads((out / "status.json").read_text())["complete"] is True and not (out / ".progress").exists()


def test_a_resumed_rerun_keeps_a_complete_run_and_refuses_another_configs_episodes(tmp_path):
    out = tmp_path / "done"
    args = ["controller=pid", "eval.episodes=2", "task.max_steps=50", "eval.trace=false"]
    p = subprocess.run(run(out, *args), cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert p.returncode == 0, p.stderr[-2000:]
    before = (out / "episodes.csv").stat().st_mtime_ns
    p = subprocess.run(run(out, *args, "eval.resume=true"), cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert p.returncode == 0 and "complete already" in p.stdout
    assert (out / "episodes.csv").stat().st_mtime_ns == before
    p = subprocess.run(run(out, *args[:-1], "task.max_steps=60", "eval.resume=true"), cwd=ROOT, capture_output=True,
                       text=True, timeout=300)
    lines = [line for line in p.stderr.splitlines() if line.strip()]
    assert p.returncode != 0 and len(lines) == 1 and "episodes are of another config" in lines[0], p.stderr[-2000:]


def sweep(out):
    return [sys.executable, "-m", "micropush.run", "-m", "controller=mpc", "curve=circle,square", "eval.episodes=3",
            "eval.trace=false", "eval.resume=true", "hydra.launcher.n_jobs=1", f"hydra.sweep.dir={out}"]


def test_a_killed_sweep_reruns_only_what_it_had_not_finished(tmp_path):
    import os

    full = tmp_path / "full"
    p = subprocess.run(sweep(full), cwd=ROOT, capture_output=True, text=True, timeout=600)
    assert p.returncode == 0, p.stderr[-2000:]
    jobs = sorted(d.name for d in full.iterdir() if d.is_dir())
    assert len(jobs) == 2

    out = tmp_path / "cut"
    proc = subprocess.Popen(sweep(out), cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)
    first = out / jobs[0] / "status.json"
    deadline = time.time() + 300
    while not (first.exists() and json.loads(first.read_text())["complete"]) and time.time() < deadline:
        time.sleep(0.05)
    os.killpg(proc.pid, signal.SIGKILL)  # the machine goes: launcher and job alike
    proc.wait()
    kept = (out / jobs[0] / "episodes.csv").stat().st_mtime_ns

    p = subprocess.run(sweep(out), cwd=ROOT, capture_output=True, text=True, timeout=600)
    assert p.returncode == 0, p.stderr[-2000:]
    assert "complete already" in p.stdout  # the finished job is kept, not rerun
    assert (out / jobs[0] / "episodes.csv").stat().st_mtime_ns == kept
    for job in jobs:
        assert (out / job / "episodes.csv").read_bytes() == (full / job / "episodes.csv").read_bytes()
