"""Structured schemas of the config groups: types, allowed ranges and one-line errors.

Each group option's YAML lists its schema first in its defaults, so Hydra composes it in struct
mode (an unknown key is an error) with the schema's types. Values live in the YAML files, which
document them with units; the schema states what is allowed. `validate` checks every node whose
type is one of these dataclasses and raises `ConfigError` with one line naming key, value and the
allowed range.

    fields.py    a field with its allowed range, and the one-line error
    plant.py     simulator, flow, curve, task (and the plant draws at a reset)
    sensing.py   what a controller sees: state, camera (and its microscope)
    control.py   PID, MPC with its nominal model, ResRL-MPC
    training.py  SAC, its validation, the reward, the logger
    studies.py   stress, variant, contender, eval
"""

from __future__ import annotations

import dataclasses
import os

from omegaconf import DictConfig, OmegaConf

from micropush.schema.calibration import CalibrationSchema  # noqa: F401
from micropush.schema.control import (  # noqa: F401  (the schemas, importable from micropush.schema)
    ExcitationSchema,
    MPCSchema,
    NominalModelSchema,
    PIDSchema,
    ResRLSchema,
)
from micropush.schema.fields import ConfigError, _check_value
from micropush.schema.plant import (  # noqa: F401  (the schemas, importable from micropush.schema)
    ChannelSchema,
    CircleSchema,
    CloverSchema,
    ConstantFlowSchema,
    EllipseSchema,
    FileCurveSchema,
    LemniscateSchema,
    NoFlowSchema,
    PlantRangesSchema,
    PoiseuilleFlowSchema,
    RoseSchema,
    RoundedPolygonSchema,
    SimulatorSchema,
    SquareSchema,
    TaskSchema,
    TurningPoiseuilleFlowSchema,
)
from micropush.schema.rig import RigSchema, ServeSchema  # noqa: F401
from micropush.schema.sensing import (  # noqa: F401  (the schemas, importable from micropush.schema)
    CameraSensingSchema,
    MicroscopeSchema,
    StateSensingSchema,
)
from micropush.schema.studies import (  # noqa: F401  (the schemas, importable from micropush.schema)
    STRESS_AXES,
    ContenderSchema,
    EvalSchema,
    PerceptionSchema,
    RecipeSchema,
    StressSchema,
    VariantSchema,
    check_trained_run,
    trained_run_name,
)
from micropush.schema.training import (  # noqa: F401  (the schemas, importable from micropush.schema)
    VALIDATION_CURVES,
    CSVLoggerSchema,
    MLflowLoggerSchema,
    NoLoggerSchema,
    RewardSchema,
    TensorboardLoggerSchema,
    TrainSchema,
    ValidationCellSchema,
    ValidationSchema,
)

# the composed config's top-level keys: the groups of conf/config.yaml's defaults list and `mode`
TOP_LEVEL = ("simulator", "flow", "sensing", "curve", "task", "controller", "eval", "train", "reward", "logger", "stress",
             "variant", "contender", "perception", "recipe", "mode", "hydra")


def check_across(cfg: DictConfig) -> None:
    """Top-level keys, then bounds that join two groups."""
    for key in cfg:
        if key not in TOP_LEVEL:  # a +key=value at the top: a typo (+evall.episodes) would be ignored
            raise ConfigError(f"{key} is not allowed: there is no top-level key {key!r} (the config's keys: "
                              f"{', '.join(k for k in TOP_LEVEL if k != 'hydra')})")
    check_trained_run(cfg)
    if "eval" in cfg and cfg.eval.seed + cfg.eval.episodes > 2**31:
        raise ConfigError(f"eval.seed={cfg.eval.seed} is not allowed with eval.episodes={cfg.eval.episodes}: the last "
                          f"seed must be below 2^31 (eval.seed + eval.episodes <= {2**31})")
    if "task" in cfg:
        for key, ranges in (("task.plant_ranges", cfg.task.get("plant_ranges")), ("train.randomize", cfg.get("train", {}).get("randomize"))):
            if ranges is not None and max(ranges.latency_steps) >= cfg.task.max_steps:
                raise ConfigError(f"{key}.latency_steps={list(ranges.latency_steps)} is not allowed: must be < "
                                  f"task.max_steps={cfg.task.max_steps} (a command would never arrive within the episode)")
    if "simulator" in cfg and "task" in cfg and cfg.simulator.latency_steps >= cfg.task.max_steps:
        raise ConfigError(f"simulator.latency_steps={cfg.simulator.latency_steps} is not allowed: must be < "
                          f"task.max_steps={cfg.task.max_steps} (a command would never arrive within the episode)")
    sensing = cfg.get("sensing")
    controller = cfg.get("controller")
    if controller is not None:
        nominal = controller.get("mpc") if controller.get("mpc") is not None else controller
        wants = [k for k, v in (("flow_model", nominal.get("flow_model") == "observed"),
                                ("drift_feedforward", bool(controller.get("drift_feedforward", False)))) if v]
        if wants and not (sensing is not None and sensing.get("observe_drift", False)):
            key = f"controller.{'mpc.' if nominal is not controller and wants[0] == 'flow_model' else ''}{wants[0]}"
            value = "observed" if wants[0] == "flow_model" else "true"
            raise ConfigError(f"{key}={value} is not allowed without the drift observer: it reads its estimate "
                              "(pass sensing.observe_drift=true)")
    if sensing is not None and sensing.get("latency") is not None and "task" in cfg and "simulator" in cfg:
        # the camera's frames late and the coil's steps: what the predictor carries, within the episode
        dt, rate = float(cfg.simulator.dt), float(sensing.frame_rate)
        steps = cfg.task.max_steps if rate * dt > 1.0 - 1e-9 else max(1, round(cfg.task.max_steps * dt * rate))
        late = int(sensing.latency) + int(cfg.simulator.latency_steps)
        if late >= steps:
            raise ConfigError(f"sensing.latency={sensing.latency} is not allowed with simulator.latency_steps="
                              f"{cfg.simulator.latency_steps}: {late} frames late must be fewer than the episode's "
                              f"{steps} frames (task.max_steps={cfg.task.max_steps} at {rate:g} fps)")


def validate(cfg: DictConfig, prefix: str = "", across: bool = True) -> None:
    """Check every schema-typed node of `cfg` (recursively); raise ConfigError on the first bad value.
    `across`: also the top-level keys and the bounds joining groups of micropush.run's config."""
    if not prefix and across:
        check_across(cfg)
    for name in cfg:
        node = cfg._get_node(name)
        key = f"{prefix}{name}"
        if not isinstance(node, DictConfig):
            continue
        schema = OmegaConf.get_type(node)
        if dataclasses.is_dataclass(schema):
            names = [f.name for f in dataclasses.fields(schema)]
            for extra in (k for k in node if k not in names):  # a +key=value under a schema
                raise ConfigError(f"{key}.{extra} is not allowed: {key} has no such key (its keys: "
                                  f"{', '.join(n for n in names if not n.startswith('_'))})")
            for f in dataclasses.fields(schema):
                if f.name.startswith("_") or OmegaConf.is_interpolation(node, f.name):
                    continue  # an interpolated value is checked where it is defined
                _check_value(f"{key}.{f.name}", node[f.name], f.metadata)
            check = getattr(schema, "cross_check", None)
            if check is not None:
                check(node, key)
        validate(node, prefix=f"{key}.")


def register() -> None:
    """Put the schemas in Hydra's ConfigStore as `schema/<group>/<name>`; each YAML option lists its own."""
    from hydra.core.config_store import ConfigStore

    cs = ConfigStore.instance()
    for group, name, node in (
        ("simulator", "default", SimulatorSchema),
        ("flow", "none", NoFlowSchema),
        ("flow", "constant", ConstantFlowSchema),
        ("flow", "poiseuille", PoiseuilleFlowSchema),
        ("flow", "poiseuille_turning", TurningPoiseuilleFlowSchema),
        ("curve", "circle", CircleSchema),
        ("curve", "clover", CloverSchema),
        ("curve", "square", SquareSchema),
        ("curve", "ellipse", EllipseSchema),
        ("curve", "lemniscate", LemniscateSchema),
        ("curve", "rose", RoseSchema),
        ("curve", "rounded_polygon", RoundedPolygonSchema),
        ("curve", "file", FileCurveSchema),
        ("task", "default", TaskSchema),
        ("sensing", "state", StateSensingSchema),
        ("sensing", "camera", CameraSensingSchema),
        ("controller", "pid", PIDSchema),
        ("controller", "excitation", ExcitationSchema),
        ("calibration", "default", CalibrationSchema),
        ("serve", "default", ServeSchema),
        ("rig", "default", RigSchema),
        ("controller", "mpc", MPCSchema),
        ("controller", "resrl", ResRLSchema),
        ("train", "default", TrainSchema),
        ("reward", "paper", RewardSchema),
        ("eval", "default", EvalSchema),
        ("stress", "default", StressSchema),
        ("variant", "default", VariantSchema),
        ("contender", "default", ContenderSchema),
        ("perception", "default", PerceptionSchema),
        ("recipe", "default", RecipeSchema),
        ("logger", "none", NoLoggerSchema),
        ("logger", "csv", CSVLoggerSchema),
        ("logger", "tensorboard", TensorboardLoggerSchema),
        ("logger", "mlflow", MLflowLoggerSchema),
    ):
        cs.store(group=f"schema/{group}", name=name, node=node)
    if not OmegaConf.has_resolver("curve_label"):
        OmegaConf.register_new_resolver("curve_label", curve_label)
    if not OmegaConf.has_resolver("snapshot_label"):
        OmegaConf.register_new_resolver("snapshot_label", snapshot_label)
    if not OmegaConf.has_resolver("training_name"):
        OmegaConf.register_new_resolver("training_name", training_name)
    if not OmegaConf.has_resolver("pid"):
        # cached, so that a sweep's jobs (which get the launching process's resolver cache) share it
        OmegaConf.register_new_resolver("pid", lambda: os.getpid(), use_cache=True)


def training_name(curve: str, alpha, protocol: str, seed) -> str:
    """A residual training's one name: its train.dir's (runs/train/<name>), its sweep job's and its
    shipped policy's. `resrl_<curve>_a<100 alpha, 3 digits>[_<protocol>]_s<seed>`, the protocol
    left out for the paper's (train=sac): resrl_clover_a015_s0, resrl_clover_a030_fast_s2."""
    if alpha is None:
        bound = "none"
    else:
        percent = f"{round(float(alpha) * 100, 6):g}"  # 0.15 -> 15, 0.125 -> 12.5: two alphas, two names
        bound = percent.zfill(3) if "." not in percent else percent.replace(".", "p")
    suffix = "" if protocol == "sac" else f"_{protocol}"
    return f"resrl_{str(curve).replace('-', '_')}_a{bound}{suffix}_s{seed}"


def snapshot_label(path: str) -> str:
    """A run directory's name for a training snapshot (runs/train/<training>/snapshots/step_N.pt):
    `<training>-step_N`, unique across sweeps that evaluate different snapshots."""
    from pathlib import Path

    p = Path(str(path))
    return f"{p.parent.parent.name}-{p.stem}"


def curve_label(choice: str, path: str | None = None) -> str:
    """A run directory's name for its curve: the group option, and a file curve's file stem
    (`file-my_curve`), so that a sweep over curve files gives each its own directory."""
    from pathlib import Path

    if choice == "file" and path:
        return f"file-{Path(str(path)).stem}"
    return str(choice)
