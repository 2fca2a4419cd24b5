"""Every config composes and instantiates; bad input fails in one line and writes nothing."""

import itertools
import subprocess
import sys
from pathlib import Path

import pytest
from hydra import compose, initialize_config_dir

from micropush.build import build_controller, build_task
from micropush.run import CONF_DIR
from micropush.schema import ConfigError, validate

ROOT = Path(__file__).resolve().parent.parent


def options(group):
    return sorted(p.stem for p in (Path(CONF_DIR) / group).glob("*.yaml"))


GROUP_NAMES = ("simulator", "flow", "curve", "task", "controller", "eval", "train")
COMBOS = list(itertools.product(*(options(g) for g in GROUP_NAMES)))


@pytest.fixture(scope="module")
def tiny_policy(tmp_path_factory):
    import torch

    from micropush.control.residual import OBS_DIM
    from micropush.learn.networks import ResidualPolicy

    path = tmp_path_factory.mktemp("policy") / "policy.pt"
    torch.save({"state_dict": ResidualPolicy(OBS_DIM, 2, [8]).state_dict(), "hidden": [8], "obs_dim": OBS_DIM}, path)
    return path


@pytest.mark.parametrize("sim,flow,curve,task,controller,ev,train", COMBOS)
def test_every_config_composes_and_builds(sim, flow, curve, task, controller, ev, train, tiny_policy):
    overrides = [f"{g}={o}" for g, o in zip(GROUP_NAMES, (sim, flow, curve, task, controller, ev, train))]
    if controller == "resrl":
        overrides.append(f"controller.policy={tiny_policy}")
    with initialize_config_dir(config_dir=CONF_DIR, version_base="1.3"):
        cfg = compose(config_name="config", overrides=overrides)
    validate(cfg)
    t = build_task(cfg)
    c = build_controller(cfg)
    assert len(t.base_waypoints) == cfg.curve.n_waypoints
    assert hasattr(c, "act") and hasattr(c, "reset")


def test_struct_mode_rejects_unknown_keys():
    with initialize_config_dir(config_dir=CONF_DIR, version_base="1.3"):
        with pytest.raises(Exception, match="robot_radus"):
            compose(config_name="config", overrides=["simulator.robot_radus=3"])


def test_validate_names_key_value_and_range():
    with initialize_config_dir(config_dir=CONF_DIR, version_base="1.3"):
        cfg = compose(config_name="config", overrides=["simulator.cell_radius=-2"])
    with pytest.raises(ConfigError, match=r"simulator\.cell_radius=-2\.0 is not allowed: must be > 0"):
        validate(cfg)


BAD = [
    ("controller=nosuch", "controller=nosuch", "allowed: mpc, mpc_measured, pid, resrl"),
    ("curve=spiral", "curve=spiral", "circle, clover, square"),
    ("simulator.robot_radius=-1", "simulator.robot_radius=-1.0", "> 0"),
    ("curve=circle curve.radius=-5", "curve.radius=-5.0", "> 0"),
    ("simulator.v_max=0", "simulator.v_max=0.0", "> 0"),
    ("curve.n_waypoints=2", "curve.n_waypoints=2", ">= 3"),
    ("flow.u_min=11 flow.u_max=10", "flow.u_min=11.0", "<= flow.u_max=10.0"),
    ("simulator.mu_static=nan", "simulator.mu_static=nan", ">= 0"),
    ("controller=pid controller.kp=fast", "controller.kp=fast", "Float"),
    ("controller=mpc controller.flow_model=psychic", "controller.flow_model='psychic'", "none, measured"),
    ("-m curve=circle,spiral", "curve=spiral", "circle, clover, square"),
    ("mode=train controller=resrl train.loss=jax", "train.loss='jax'", "fused, torchrl"),
    ("controller=resrl controller.alpha=0.3", "controller.alpha=0.3", "trained with alpha=0.15"),
]


@pytest.mark.parametrize("args,names,allowed", BAD)
def test_bad_input_fails_in_one_line_and_writes_nothing(tmp_path, args, names, allowed):
    cmd = [sys.executable, "-m", "micropush.run", *args.split(), "eval.episodes=1", "task.max_steps=5",
           f"hydra.run.dir={tmp_path}/run", f"hydra.sweep.dir={tmp_path}/sweep"]
    p = subprocess.run(cmd, capture_output=True, text=True, cwd=ROOT, timeout=120)
    assert p.returncode != 0
    lines = [line for line in p.stderr.splitlines() if line.strip()]
    assert len(lines) == 1, p.stderr
    assert names in lines[0] and allowed in lines[0], lines[0]
    assert not list(tmp_path.rglob("episodes.csv"))


@pytest.mark.parametrize("experiment", ["alpha_sweep", "main_table"])
def test_experiments_compose(experiment):
    with initialize_config_dir(config_dir=CONF_DIR, version_base="1.3"):
        cfg = compose(config_name="config", overrides=[f"experiment={experiment}"], return_hydra_config=True)
    assert cfg.hydra.mode.name == "MULTIRUN"
    params = cfg.hydra.sweeper.params
    if experiment == "alpha_sweep":
        assert cfg.mode == "train" and cfg.train.final_eval
        assert [float(a) for a in params["controller.alpha"].split(",")] == [0.05, 0.15, 0.30]
    else:
        assert set(params["controller"].split(",")) == {"pid", "mpc", "mpc_measured", "resrl"}
        assert set(params["curve"].split(",")) == {"circle", "clover", "square"}


def test_slurm_launcher_composes_and_instantiates():
    from hydra.utils import instantiate

    with initialize_config_dir(config_dir=CONF_DIR, version_base="1.3"):
        cfg = compose(config_name="config", overrides=["experiment=alpha_sweep", "hydra/launcher=slurm",
                                                        "hydra.sweep.dir=/tmp/sweep"], return_hydra_config=True)
    launcher = instantiate(cfg.hydra.launcher)
    assert type(launcher).__name__ == "SlurmLauncher"
    assert cfg.hydra.launcher.timeout_min >= 240
