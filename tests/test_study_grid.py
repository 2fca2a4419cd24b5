"""A study's published rows come only from a sweep of its own grid (micropush.study_grid): a run
with other settings goes to a directory of its own, and publish refuses it in one line."""

from __future__ import annotations

import pandas as pd
import pytest
from omegaconf import OmegaConf

from analysis.publish import publish_eval
from micropush import study_grid
from micropush.run import off_grid_dir


def test_the_grid_is_the_experiments_sweep_with_globs_resolved_and_optuna_ranges_open():
    assert study_grid.grid("main_table") == {"controller": ("pid", "mpc", "mpc_measured", "resrl"),
                                             "curve": ("circle", "clover", "square")}
    assert "flow_scale_1.5" in study_grid.grid("robustness")["stress"]  # glob(*) over conf/stress
    assert study_grid.grid("mpc_tuning")["controller.aim_distance"] is None  # an Optuna interval: any value
    assert study_grid.experiments_writing("runs/main_table") == ["main_table"]


def test_off_grid_names_each_setting_that_is_not_the_studys_own():
    off = study_grid.off_grid("main_table", ["experiment=main_table", "controller=pid,mpc", "curve=clover",
                                             "eval.progress=false", "hydra.launcher.n_jobs=2",
                                             "flow.scale=1.5", "controller=resrl_stress", "eval.episodes=3"])
    assert off == ["flow.scale=1.5", "controller=resrl_stress", "eval.episodes=3"]
    assert study_grid.off_grid("mpc_tuning", ["controller.aim_distance=3.7"]) == []


def test_an_off_grid_run_is_sent_to_a_directory_of_its_own(capsys):
    on = ["experiment=main_table", "controller=pid"]
    assert off_grid_dir(on) == on
    off = ["experiment=main_table", "flow.scale=1.5"]
    got = off_grid_dir(off)
    assert got[:2] == off and got[2].startswith("hydra.sweep.dir=runs/main_table+")
    again = off_grid_dir(["experiment=main_table", "eval.progress=false", "flow.scale=1.5"])
    assert again[-1] == got[2]  # the same settings, the same place (an interrupted sweep resumes there)
    assert off_grid_dir([*off, "eval.episodes=3"])[-1] != got[2]
    assert "flow.scale=1.5 is off the grid of experiment=main_table" in capsys.readouterr().err
    mine = [*off, "hydra.sweep.dir=runs/mine"]
    assert off_grid_dir(mine) == mine  # the user's own directory is theirs


def job(root, name, overrides, rows=2):
    d = root / name
    (d / ".hydra").mkdir(parents=True)
    OmegaConf.save(OmegaConf.create(overrides), d / ".hydra" / "overrides.yaml")
    pd.DataFrame({"controller": overrides[1].split("=")[1], "curve": overrides[2].split("=")[1],
                  "seed": range(rows), "success": 1.0}).to_csv(d / "episodes.csv", index=False)


def whole_grid(root):
    for i, (c, k) in enumerate((c, k) for c in study_grid.grid("main_table")["controller"]
                               for k in study_grid.grid("main_table")["curve"]):
        job(root, f"{i}_{c}_{k}", ["experiment=main_table", f"controller={c}", f"curve={k}"])


def test_publish_refuses_off_grid_rows_and_a_partial_sweep_and_writes_nothing(tmp_path):
    out = tmp_path / "results"
    off = tmp_path / "off"
    whole_grid(off)
    job(off, "12_pid_clover", ["experiment=main_table", "controller=pid", "curve=clover", "eval.episodes=3"])
    with pytest.raises(SystemExit, match=r"12_pid_clover: eval.episodes=3 is off the grid of experiment=main_table "
                                         r"\(controller, curve\)"):
        publish_eval("main_table", [str(off)], [], out, experiments=["main_table"])
    partial = tmp_path / "partial"
    job(partial, "0_pid_clover", ["experiment=main_table", "controller=pid", "curve=clover"])
    with pytest.raises(SystemExit, match=r"11 of the grid's jobs of experiment=main_table have not run"):
        publish_eval("main_table", [str(partial)], [], out, experiments=["main_table"])
    other = tmp_path / "other"
    job(other, "0_pid_clover", ["experiment=generalisation", "controller=pid", "curve=clover"])
    with pytest.raises(SystemExit, match=r"it ran experiment=generalisation, not the main_table study's"):
        publish_eval("main_table", [str(other)], [], out, experiments=["main_table"])
    bare = tmp_path / "bare" / "0"
    bare.mkdir(parents=True)
    pd.DataFrame({"seed": [0]}).to_csv(bare / "episodes.csv", index=False)
    with pytest.raises(SystemExit, match=r"no .hydra/overrides.yaml"):
        publish_eval("main_table", [str(bare.parent)], [], out, experiments=["main_table"])
    assert not out.exists()
    whole = tmp_path / "whole"
    whole_grid(whole)
    publish_eval("main_table", [str(whole)], [], out, experiments=["main_table"])
    assert len(pd.read_csv(out / "main_table" / "episodes.csv")) == 24
    # a partial sweep of a study that keeps the rows it did not rerun is not refused
    publish_eval("main_table", [str(partial)], [], out, keep="controller", experiments=["main_table"])
