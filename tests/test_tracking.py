"""The `logger` group end to end: CSV (default), TensorBoard and a real local MLflow store mirror
what the result files hold; the logger never enters the result rows; a bad logger is one line."""

import subprocess
import sys
from pathlib import Path

import pandas as pd
import pytest

ROOT = Path(__file__).resolve().parent.parent
EVAL = ["controller=pid", "curve=circle", "eval.episodes=2", "task.max_steps=150", "eval.progress=false"]


def micropush(*args, timeout=600):
    p = subprocess.run([sys.executable, "-m", "micropush.run", *args], capture_output=True, text=True, cwd=ROOT,
                       timeout=timeout)
    return p


def test_the_default_csv_logger_mirrors_the_evaluation_and_stays_out_of_its_rows(tmp_path):
    out = tmp_path / "run"
    p = micropush(*EVAL, f"hydra.run.dir={out}")
    assert p.returncode == 0, p.stderr[-2000:]
    episodes = pd.read_csv(out / "episodes.csv")
    assert not [c for c in episodes.columns if c.startswith("logger")]
    success = (out / "logs" / "scalars" / "eval" / "success.csv").read_text().split(",")
    assert success[0] == "0" and float(success[1]) == pytest.approx(episodes.success.mean())
    # another logger computes the same rows, byte for byte
    again = tmp_path / "none"
    p = micropush(*EVAL, "logger=none", f"hydra.run.dir={again}")
    assert p.returncode == 0, p.stderr[-2000:]
    assert (again / "episodes.csv").read_bytes() == (out / "episodes.csv").read_bytes()
    assert not (again / "logs").exists()


def test_a_training_and_an_evaluation_reach_a_real_local_mlflow_store(tmp_path):
    mlflow = pytest.importorskip("mlflow")  # the tracking extra; make setup installs it
    store = f"sqlite:///{tmp_path / 'mlflow.db'}"
    common = ["logger=mlflow", f"logger.tracking_uri={store}", f"logger.artifact_location={tmp_path / 'artifacts'}"]
    train = tmp_path / "smoke"
    p = micropush("mode=train", "controller=resrl", "train=smoke", "task.max_steps=250", "train.progress=false",
                  f"train.dir={train}", f"hydra.run.dir={train}/hydra", *common)
    assert p.returncode == 0, p.stderr[-3000:]
    run = tmp_path / "eval"
    p = micropush(*EVAL, f"hydra.run.dir={run}", *common)
    assert p.returncode == 0, p.stderr[-3000:]

    client = mlflow.tracking.MlflowClient(tracking_uri=store)
    experiment = client.get_experiment_by_name("micropush")
    runs = {r.data.tags["mlflow.runName"]: r for r in client.search_runs([experiment.experiment_id])}
    assert set(runs) == {"smoke", "eval"}
    log = pd.read_csv(train / "eval.csv")
    history = client.get_metric_history(runs["smoke"].info.run_id, "train/val_cte_diff")
    assert [m.step for m in history] == log.step.tolist()
    assert [m.value for m in history] == pytest.approx(log.val_cte_diff.tolist())
    assert runs["smoke"].data.params["train.total_steps"] == "300"
    episodes = pd.read_csv(run / "episodes.csv")
    assert runs["eval"].data.metrics["eval/success"] == pytest.approx(episodes.success.mean())
    assert runs["eval"].data.params["controller.kp"] == "15.0"


def test_tensorboard_gets_the_evaluation_summary(tmp_path):
    pytest.importorskip("tensorboard")
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    run = tmp_path / "eval"
    p = micropush(*EVAL, f"hydra.run.dir={run}", "logger=tensorboard", f"logger.log_dir={tmp_path / 'tb'}")
    assert p.returncode == 0, p.stderr[-2000:]
    events = EventAccumulator(str(tmp_path / "tb" / "eval")).Reload()
    [point] = events.Scalars("eval/success")
    assert point.step == 0 and point.value == pytest.approx(pd.read_csv(run / "episodes.csv").success.mean())


def test_a_logger_that_cannot_start_is_one_line_and_the_run_writes_nothing(tmp_path):
    out = tmp_path / "run"
    p = micropush(*EVAL, f"hydra.run.dir={out}", "logger=csv", "logger._target_=no_such_tracker.Logger")
    assert p.returncode == 2
    lines = p.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("micropush: error: logger") and "no_such_tracker" in lines[0]
    assert not out.exists()
