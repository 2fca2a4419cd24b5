"""The shipped policy: controller=resrl loads it by default on a fresh clone, and its sidecar is complete."""

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import torch

from micropush.control.policy_file import SHIPPED, load_policy, resolve_policy

ROOT = Path(__file__).resolve().parent.parent


def test_default_resrl_policy_is_shipped_with_its_sidecar():
    path = resolve_policy("resrl_clover_a015")
    assert path == SHIPPED / "resrl_clover_a015" / "policy.pt" and path.stat().st_size < 1_000_000
    sidecar = json.loads(path.with_suffix(".json").read_text())
    assert sidecar["steps"] == 500_000 and sidecar["seed"] == 0
    assert sidecar["config"]["controller"]["alpha"] == 0.15 and sidecar["choices"]["curve"] == "clover"
    assert sidecar["commit"] and sidecar["final_eval"]["step"] == 500_000
    assert sidecar["test_eval"]["n"] == 20


def test_resrl_runs_on_its_defaults(tmp_path):
    p = subprocess.run([sys.executable, "-m", "micropush.run", "controller=resrl", "curve=clover", "eval.episodes=2",
                        "eval.progress=false", f"hydra.run.dir={tmp_path}"], capture_output=True, text=True,
                       cwd=ROOT, timeout=600)
    assert p.returncode == 0, p.stderr[-2000:]
    episodes = pd.read_csv(tmp_path / "episodes.csv")
    assert episodes["controller.policy"].iloc[0] == "resrl_clover_a015" and len(episodes) == 2
    # seeds 0 and 1 are among the shipped policy's 20/20 test successes
    assert list(episodes.outcome) == ["success", "success"]


def test_shipped_policy_actions_on_fixed_observations_are_the_recorded_ones():
    policy = load_policy(resolve_policy("resrl_clover_a015"))
    ramp = torch.tensor(np.linspace(-0.05, 0.05, 16), dtype=torch.float32)
    got = [policy(x).numpy() for x in (torch.zeros(16), ramp, -ramp)]
    want = [[0.3864697813987732, -0.3972184956073761], [0.9906848669052124, -0.9988527894020081],
            [-0.0579250305891037, 1.0]]
    for g, w in zip(got, want):
        assert g == pytest.approx(w, abs=1e-6)


def test_the_main_job_is_resrl_mpc_on_clover():
    from hydra import compose, initialize_config_dir

    from micropush.run import CONF_DIR

    with initialize_config_dir(config_dir=CONF_DIR, version_base="1.3"):
        cfg = compose(config_name="config", return_hydra_config=True)
    assert cfg.hydra.runtime.choices.controller == "resrl" and cfg.hydra.runtime.choices.curve == "clover"
    assert cfg.controller.policy == "resrl_clover_a015" and cfg.controller.alpha == 0.15
