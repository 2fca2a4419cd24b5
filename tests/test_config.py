"""Every config composes and instantiates; bad input fails in one line and writes nothing."""

import dataclasses
import itertools
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from hydra import compose, initialize_config_dir
from omegaconf import OmegaConf

from micropush.build import build_controller, build_task
from micropush.config import CONF_DIR, compose_config
from micropush.control.policy_file import SHIPPED, read_sidecar, resolve_policy
from micropush.schema import ConfigError, ContenderSchema, VariantSchema, trained_run_name, validate

ROOT = Path(__file__).resolve().parent.parent


def options(group):
    return sorted(p.stem for p in (Path(CONF_DIR) / group).glob("*.yaml"))


CURVE_FILE = ROOT / "tests" / "data" / "kidney.csv"
GROUP_NAMES = ("simulator", "flow", "curve", "task", "controller", "eval", "train")  # stress: its own test


def covering(groups) -> list[tuple]:
    """Every pair of options of the two groups with the most options (curve x controller), the
    other groups' options cycling through them: every option of every group, in few combinations."""
    opts = [options(g) for g in groups]
    i, j = sorted(range(len(groups)), key=lambda k: len(opts[k]))[-2:]
    combos = []
    for k, (a, b) in enumerate(itertools.product(opts[i], opts[j])):
        combo = [o[k % len(o)] for o in opts]
        combo[i], combo[j] = a, b
        combos.append(tuple(combo))
    return combos


FAST = covering(GROUP_NAMES)
# the whole product runs with make test-slow (each combination costs about half a second)
COMBOS = FAST + [pytest.param(*c, marks=pytest.mark.slow)
                 for c in itertools.product(*(options(g) for g in GROUP_NAMES)) if c not in set(FAST)]


def test_the_default_combinations_cover_every_option_and_pair_curve_with_controller():
    for g, column in zip(GROUP_NAMES, zip(*FAST)):
        assert set(column) == set(options(g)), g
    c, k = GROUP_NAMES.index("curve"), GROUP_NAMES.index("controller")
    assert {(x[c], x[k]) for x in FAST} == set(itertools.product(options("curve"), options("controller")))


@pytest.fixture(scope="module")
def tiny_policy(tmp_path_factory):
    import torch

    from micropush.control.policy_file import ResidualPolicy, save_policy
    from micropush.control.residual import OBS_DIM

    torch.manual_seed(0)  # a fixed tiny policy: its actions are not zero
    sidecar = {"config": {"controller": {"alpha": 0.15, "gate": True, "observe_flow": False}}}  # what it runs as
    return save_policy(ResidualPolicy(OBS_DIM, 2, [8]), tmp_path_factory.mktemp("policy") / "policy.pt", sidecar)


@pytest.mark.parametrize("sim,flow,curve,task,controller,ev,train", COMBOS)
def test_every_config_composes_and_builds(sim, flow, curve, task, controller, ev, train, tiny_policy):
    overrides = [f"{g}={o}" for g, o in zip(GROUP_NAMES, (sim, flow, curve, task, controller, ev, train))]
    if curve == "file":
        overrides.append(f"curve.path={CURVE_FILE}")
    if controller == "resrl":
        overrides.append(f"controller.policy={tiny_policy}")
    if controller == "pid_observed":  # it reads the drift observer, which the sensing runs on request
        overrides.append("sensing.observe_drift=true")
    with initialize_config_dir(config_dir=CONF_DIR, version_base="1.3"):
        cfg = compose(config_name="config", overrides=overrides)
    validate(cfg)
    t = build_task(cfg)
    c = build_controller(cfg)
    assert len(t.base_waypoints) == cfg.curve.n_waypoints
    # a real controller: a command within the envelope, and a different one for a different state
    rng_task, rng_ctl = np.random.default_rng(0), np.random.default_rng(1)
    obs = t.reset(rng_task)
    c.reset(rng_ctl)
    u0 = np.asarray(c.act(obs), dtype=float)
    moved = dataclasses.replace(obs, p_r=obs.p_r + np.array((-6.0, 4.0)))
    c.reset(rng_ctl)
    u1 = np.asarray(c.act(moved), dtype=float)
    v_max = cfg.simulator.v_max
    bound = v_max * (1 + cfg.controller.get("alpha", 0.0) * 2**0.5)  # the residual box adds up to sqrt(2) alpha v_max
    assert np.linalg.norm(u0) <= bound + 1e-6
    assert np.isfinite(u0).all() and not np.allclose(u0, u1)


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
    ("controller=nosuch", "controller=nosuch", "allowed: excitation, mpc, mpc_measured, mpc_rig, mpc_stress, pid, pid_observed, pid_stress, resrl"),
    ("curve=spiral", "curve=spiral", "circle, circle_large, circle_small, clover, ellipse, file"),
    ("simulator.robot_radius=-1", "simulator.robot_radius=-1.0", "> 0"),
    ("curve=circle curve.radius=-5", "curve.radius=-5.0", "> 0"),
    ("simulator.v_max=0", "simulator.v_max=0.0", "> 0"),
    ("curve.n_waypoints=2", "curve.n_waypoints=2", ">= 3"),
    ("flow.u_min=11 flow.u_max=10", "flow.u_min=11.0", "<= flow.u_max=10.0"),
    ("simulator.mu_static=nan", "simulator.mu_static=nan", ">= 0"),
    ("controller=pid controller.kp=fast", "controller.kp=fast", "Float"),
    ("controller=mpc controller.flow_model=psychic", "controller.flow_model='psychic'", "none, measured"),
    ("-m curve=circle,spiral", "curve=spiral", "circle, circle_large, circle_small, clover, ellipse, file"),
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


def _targets():
    from omegaconf import DictConfig

    from micropush.config import compose_config

    cases, seen = [], set()  # each target once, from its base option (mpc, not its variant mpc_measured)
    for group in ("simulator", "flow", "curve", "task", "controller", "reward", "sensing"):
        for option in options(group):
            extra = [f"curve.path={CURVE_FILE}"] if option == "file" else []
            node = compose_config([f"{group}={option}", *extra])[group]
            nodes = [(f"{group}={option}", node)] + [(f"{group}={option} {k}", v) for k, v in node.items()
                                                      if isinstance(v, DictConfig) and v.get("_target_")]
            for name, n in nodes:
                if n.get("_target_") and n._target_ not in seen:
                    seen.add(n._target_)
                    cases.append((name, n))
    return cases


@pytest.mark.parametrize("name,node", _targets(), ids=lambda v: v if isinstance(v, str) else "")
def test_constructors_hold_no_values_of_their_own(name, node):
    """Every value a YAML sets is defined there alone: the constructor it is passed to has no
    default for it (micropush.config.make builds a component with the shipped values)."""
    import inspect

    from hydra.utils import get_class, get_method
    from omegaconf import OmegaConf

    target = node._target_
    obj = get_class(target) if target.rsplit(".", 1)[1][0].isupper() else get_method(target)
    params = inspect.signature(obj).parameters
    values = OmegaConf.to_container(node, resolve=True)
    passed = [k for k, v in values.items() if not k.startswith("_") and k in params and not isinstance(v, dict)]
    assert passed, f"{name}: none of its values reaches {target}"
    defaulted = [k for k in passed if params[k].default is not inspect.Parameter.empty]
    assert not defaulted, f"{name}: {target} has its own defaults for {', '.join(defaulted)}, which the YAML sets"


def test_the_nominal_model_and_the_envelope_have_no_values_of_their_own():
    import dataclasses
    import inspect

    from micropush.control.model import NominalModel
    from micropush.sim.actuation import Actuator, envelope
    from micropush.sim.channel import Channel

    for cls in (NominalModel, Channel):
        assert all(f.default is dataclasses.MISSING for f in dataclasses.fields(cls) if f.init), cls
    for fn in (Actuator, envelope):
        assert all(p.default is inspect.Parameter.empty for p in inspect.signature(fn).parameters.values()), fn


def test_the_controller_keeps_its_belief_when_the_plant_changes():
    from micropush.build import build_controller, build_task
    from micropush.config import compose_config

    cfg = compose_config(["controller=mpc_measured", "simulator.cell_radius=12", "simulator.v_max=40",
                          "simulator.flow_coupling_cell=0.5"])
    assert build_task(cfg).plant.a_c == 12.0 and build_task(cfg).plant.v_max == 40.0
    belief = build_controller(cfg).model
    assert (belief.cell_radius, belief.v_max, belief.flow_coupling_cell) == (12.0, 40.0, 0.5)  # default: believes the plant
    cfg = compose_config(["controller=mpc_measured", "simulator.cell_radius=12", "controller.model.cell_radius=10"])
    ctl = build_controller(cfg)
    assert build_task(cfg).plant.a_c == 12.0 and ctl.model.cell_radius == 10.0 and ctl.R == 17.0  # a set belief wins
    cfg = compose_config(["controller=resrl", "controller.alpha=0", "controller.model.v_max=30"])
    ctl = build_controller(cfg)
    assert ctl.mpc.v_max == 30.0 and ctl.v_max == 30.0 and build_task(cfg).plant.v_max == 50.0


def test_every_stress_level_composes_and_keeps_the_controllers_belief():
    """Each conf/stress option changes the plant only; where it touches a modelled quantity (the
    cell radius) it pins the belief to the shipped value, checked here against the simulator file."""
    from micropush.build import build_controller, build_task, nominal_model
    from micropush.config import compose_config

    shipped = compose_config([])
    stresses = options("stress")
    assert len(stresses) >= 21 and "nominal" in stresses
    for stress in stresses:
        cfg = compose_config([f"stress={stress}", "controller=mpc"])
        validate(cfg)
        assert cfg.stress.axis and np.isfinite(cfg.stress.level)
        assert nominal_model(cfg).cell_radius == shipped.simulator.cell_radius
        assert nominal_model(cfg) == nominal_model(compose_config(["controller=mpc"]))  # the belief never moves
        build_task(cfg), build_controller(cfg)
    cfg = compose_config(["stress=friction_2x"])
    assert (cfg.simulator.mu_static, cfg.simulator.mu_kinetic) == (2 * shipped.simulator.mu_static, 2 * shipped.simulator.mu_kinetic)
    cfg = compose_config(["stress=friction_0.5x"])
    assert (cfg.simulator.mu_static, cfg.simulator.mu_kinetic) == (0.5 * shipped.simulator.mu_static, 0.5 * shipped.simulator.mu_kinetic)
    assert compose_config(["stress=flow_scale_1.5"]).flow.scale == 1.5
    assert compose_config(["stress=latency_2"]).simulator.latency_steps == 2


def test_the_robustness_experiment_sweeps_every_stress_controller_and_curve():
    with initialize_config_dir(config_dir=CONF_DIR, version_base="1.3"):
        cfg = compose(config_name="config", overrides=["experiment=robustness"], return_hydra_config=True)
    params = cfg.hydra.sweeper.params
    assert params["stress"] == "glob(*)" and set(params["controller"].split(",")) == {"pid", "mpc", "mpc_measured", "resrl"}
    assert set(params["curve"].split(",")) == {"clover", "square"} and cfg.task.max_steps == 3000


CONTENDERS = options("contender")


@pytest.mark.parametrize("contender", CONTENDERS)
def test_every_contender_composes_as_its_controller_or_variant(contender):
    cfg = compose_config([f"+contender={contender}"])
    validate(cfg)
    assert OmegaConf.get_type(cfg.contender) is ContenderSchema and cfg.contender.name == contender
    target = cfg.controller._target_.rsplit(".", 1)[-1]
    if contender.startswith("stress_"):
        variant = compose_config([f"+variant={contender.removeprefix('stress_')}"])
        assert target == "ResidualMPCController" and cfg.variant == variant.variant
        # one name per trained run: the contender's is its policy's and its train.dir's, and the
        # shipped copy (make ship-stress-policy) is that variant's training
        assert cfg.controller.policy == contender == trained_run_name(cfg.variant.name)
        assert cfg.train.dir == variant.train.dir == f"runs/train/{contender}"
        if (SHIPPED / cfg.controller.policy / "policy.pt").is_file():
            sidecar = read_sidecar(resolve_policy(cfg.controller.policy))
            assert sidecar["seed"] == variant.train.seed and sidecar["config"]["train"]["dir"] == variant.train.dir
            for key in ("alpha", "gate", "observe_flow"):
                assert sidecar["config"]["controller"][key] == variant.controller[key], key
            # which MPC the residual corrects (a sidecar without the record: the paper-flow MPC)
            assert sidecar["config"]["controller"].get("nominal", "mpc") == variant.controller.nominal
        for key in ("alpha", "gate", "observe_flow", "nominal"):
            assert cfg.controller[key] == variant.controller[key], key
    else:
        expected = {"pid": "PIDController", "pid_stress": "PIDController", "mpc": "MPCController",
                    "mpc_measured": "MPCController", "mpc_stress": "MPCController",
                    "resrl_nominal": "ResidualMPCController"}[contender]
        assert target == expected and "variant" not in cfg
        assert contender != "mpc_measured" or cfg.controller.flow_model == "measured"


@pytest.mark.parametrize("variant", options("variant"))
def test_every_variant_declares_its_name_and_keeps_its_runs_one_name(variant):
    cfg = compose_config([f"+variant={variant}", "mode=train"])
    validate(cfg)
    assert OmegaConf.get_type(cfg.variant) is VariantSchema and cfg.variant.name == variant and cfg.variant.about
    assert cfg.train.dir == f"runs/train/{trained_run_name(variant)}"
    for bad, named in ((["train.dir=runs/train/elsewhere"], "train.dir='runs/train/elsewhere' is not allowed"),
                       (["+variant.alpha=0.3"], "variant.alpha is not allowed: variant has no such key")):
        with pytest.raises(ConfigError, match=named):
            validate(compose_config([f"+variant={variant}", *bad]))


def test_every_variant_has_its_contender_and_the_stress_eval_sweeps_them_on_the_flow_axis():
    variants = sorted(p.stem for p in (Path(CONF_DIR) / "variant").glob("*.yaml"))
    assert {f"stress_{v}" for v in variants} <= set(CONTENDERS)
    names = [compose_config([f"+contender=stress_{v}"]).controller.policy for v in variants]
    assert names == [trained_run_name(v) for v in variants]  # one shipped name per training
    with initialize_config_dir(config_dir=CONF_DIR, version_base="1.3"):
        cfg = compose(config_name="config", overrides=["experiment=stress_eval"], return_hydra_config=True)
    params = cfg.hydra.sweeper.params
    assert params["+contender"] == "glob(*)" and set(params["curve"].split(",")) == {"clover", "square", "circle"}
    levels = params["stress"].split(",")
    assert levels[0] == "nominal" and all((Path(CONF_DIR) / "stress" / f"{s}.yaml").exists() for s in levels)
    assert [compose_config([f"stress={s}"]).flow.scale for s in levels] == [1.0, 1.25, 1.5, 2.0, 3.0]


@pytest.mark.parametrize("protocol,alpha,seed,name", [("sac", 0.15, 0, "resrl_clover_a015_s0"),
                                                       ("fast", 0.3, 2, "resrl_clover_a030_fast_s2"),
                                                       ("lean", 0.05, 1, "resrl_clover_a005_lean_s1")])
def test_an_alpha_sweep_run_has_one_name(protocol, alpha, seed, name):
    """Its train.dir's, its sweep job's directory and the policy it ships as (micropush.ship_policy
    ships runs/train/<name> as <name>) are one name, as for the stress runs."""
    from hydra.core.hydra_config import HydraConfig

    with initialize_config_dir(config_dir=CONF_DIR, version_base="1.3"):
        cfg = compose(config_name="config", overrides=["experiment=alpha_sweep", f"train={protocol}",
                                                        f"controller.alpha={alpha}", f"train.seed={seed}"],
                      return_hydra_config=True)
    hc = HydraConfig.instance()
    before = hc.cfg
    hc.set_config(cfg)
    try:
        assert cfg.train.dir == f"runs/train/{name}" and cfg.hydra.sweep.subdir == name
    finally:
        hc.cfg = before


def test_every_shipped_residual_is_named_as_its_training():
    """A shipped policy's name is its training's train.dir's; the alpha sweep's also follow the
    naming rule from the alpha, protocol and seed the sidecar records."""
    from micropush.control.policy_file import SHIPPED, read_sidecar
    from micropush.schema import training_name

    shipped = sorted(SHIPPED.glob("*/policy.pt"))
    assert len(shipped) >= 30
    for policy in shipped:
        sidecar, name = read_sidecar(policy), policy.parent.name
        assert sidecar["config"]["train"]["dir"] == f"runs/train/{name}", name
        if name.startswith("resrl_"):
            c = sidecar["config"]
            assert name == training_name(sidecar["choices"]["curve"], c["controller"]["alpha"],
                                         sidecar["choices"]["train"], c["train"]["seed"]), name
    assert training_name("clover", 0.125, "fast", 0) != training_name("clover", 0.12, "fast", 0)
