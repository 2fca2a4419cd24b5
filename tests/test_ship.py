"""Shipping a policy: only a finished training's, copied with its sidecar, loadable by name."""

import json
from pathlib import Path

import pytest
import torch

from micropush.control.policy_file import SHIPPED, ResidualPolicy, load_policy, read_sidecar, save_policy
from micropush.ship_policy import ShipError, contender_target, ship, ship_contender


def trained(tmp_path, steps, total=500):
    run = tmp_path / "resrl_test"
    policy = ResidualPolicy(16, 2, [8, 8])
    save_policy(policy, run / "policy.pt", {"steps": steps, "config": {"train": {"total_steps": total}}})
    return run, policy


def test_a_finished_policy_ships_with_its_sidecar(tmp_path):
    run, policy = trained(tmp_path, steps=500)
    dest = ship(run, root=tmp_path / "policies")
    obs = torch.randn(20, 16, dtype=torch.float64)
    assert torch.equal(load_policy(dest / "policy.pt")(obs), policy(obs))
    assert read_sidecar(dest / "policy.pt") == json.loads((run / "policy.json").read_text())


def test_an_unfinished_or_unreadable_policy_is_refused_in_one_line(tmp_path):
    run, _ = trained(tmp_path, steps=300)
    with pytest.raises(ShipError, match="step 300 of 500: only a finished") as e:
        ship(run, root=tmp_path / "policies")
    assert "\n" not in str(e.value) and not (tmp_path / "policies").exists()
    (run / "policy.pt").write_bytes(b"not a policy")
    (run / "policy.json").write_text(json.dumps({"steps": 500, "config": {"train": {"total_steps": 500}}}))
    with pytest.raises(ShipError, match="is not a policy file"):
        ship(run, root=tmp_path / "policies")
    with pytest.raises(ShipError, match="its name 'Run-2' is the shipped policy's"):
        ship(tmp_path / "Run-2", root=tmp_path / "policies")


def test_the_shipped_nominal_policy_is_a_finished_one():
    sidecar = read_sidecar(SHIPPED / "resrl_clover_a015_s0" / "policy.pt")
    assert sidecar["steps"] == sidecar["config"]["train"]["total_steps"] == 500_000


def test_a_stress_contender_ships_its_training_under_the_name_it_runs(tmp_path, monkeypatch):
    """`ship --contender`: the pair (train.dir, name) comes from the real conf/contender file."""
    monkeypatch.chdir(tmp_path)  # the variant's train.dir, runs/train/stress_a030_s2, is relative
    assert contender_target("stress_a030_s2") == (Path("runs/train/stress_a030_s2"), "stress_a030_s2")
    root = tmp_path / "policies"
    with pytest.raises(ShipError, match="holds no policy.pt"):
        ship_contender("stress_a030_s2", root=root)
    run = Path("runs/train/stress_a030_s2")
    policy = ResidualPolicy(16, 2, [8, 8])
    save_policy(policy, run / "policy.pt", {"steps": 500, "config": {"train": {"total_steps": 500}}})
    assert "shipped runs/train/stress_a030_s2/policy.pt (step 500)" in ship_contender("stress_a030_s2", root=root)
    assert (root / "stress_a030_s2" / "policy.json").is_file()
    assert "is already the shipped copy" in ship_contender("stress_a030_s2", root=root)
    # a training resumed past the shipped copy, not finished: the default run keeps the copy
    save_policy(ResidualPolicy(16, 2, [8, 8]), run / "policy.pt", {"steps": 10, "config": {"train": {"total_steps": 500}}})
    assert "kept the shipped stress_a030_s2" in ship_contender("stress_a030_s2", root=root, keep_shipped=True)
    with pytest.raises(ShipError, match="step 10 of 500"):
        ship_contender("stress_a030_s2", root=root)
    obs = torch.randn(4, 16, dtype=torch.float64)
    assert torch.equal(load_policy(root / "stress_a030_s2" / "policy.pt")(obs), policy(obs))
    with pytest.raises(ShipError, match=r"contender='mpc' is not allowed: the stress contenders are stress_a\S+, .*stress_a015_s0, "):
        contender_target("mpc")


def test_ship_contender_cli_keeps_shipped_copies_and_names_the_unfinished(tmp_path):
    """`python -m micropush.ship_policy --contender` (make ship-stress-policy) where no training ran:
    each shipped policy is kept (every contender of conf/contender has one), and nothing is written."""
    import subprocess
    import sys

    p = subprocess.run([sys.executable, "-m", "micropush.ship_policy", "--contender"], capture_output=True, text=True,
                       cwd=tmp_path, timeout=120)  # train.dir is relative: nothing under tmp_path
    assert p.returncode == 0, p.stderr
    assert "stress_a030_s0: kept the shipped stress_a030_s0 (train_dir=" in p.stdout
    assert "stress_a030_fast_s2: kept the shipped stress_a030_fast_s2" in p.stdout
    assert "not shipped" not in p.stderr
    assert not (tmp_path / "runs").exists()
    p = subprocess.run([sys.executable, "-m", "micropush.ship_policy", "runs/x", "--contender"],
                       capture_output=True, text=True, cwd=tmp_path, timeout=120)
    assert p.returncode == 2 and "give either TRAIN_DIR or --contender, not both" in p.stderr
