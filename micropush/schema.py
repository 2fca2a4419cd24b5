"""Structured schemas of the config groups: types, allowed ranges and one-line errors.

Each group option's YAML lists its schema first in its defaults, so Hydra composes it in struct
mode (an unknown key is an error) with the schema's types. Values live in the YAML files, which
document them with units; the schema states what is allowed. `validate` checks every node whose
type is one of these dataclasses and raises `ConfigError` with one line naming key, value and the
allowed range.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from typing import Any, List, Optional

from omegaconf import MISSING, DictConfig, ListConfig, OmegaConf

VALIDATION_CURVES = ["circle", "clover", "square", "ellipse", "lemniscate", "rose", "rounded_polygon"]


class ConfigError(ValueError):
    """A config value that is not allowed; the message is one line."""


def _v(*, gt=None, ge=None, lt=None, le=None, choices=None, unit: str = "") -> Any:
    """A required schema field with an allowed range (strict gt/lt, inclusive ge/le) or choices."""
    meta = {"gt": gt, "ge": ge, "lt": lt, "le": le, "choices": choices, "unit": unit}
    return field(default=MISSING, metadata=meta)


def _opt(*, gt=None, ge=None, lt=None, le=None, unit: str = "") -> Any:
    """An optional schema field (default null) with an allowed range when set."""
    meta = {"gt": gt, "ge": ge, "lt": lt, "le": le, "choices": None, "unit": unit}
    return field(default=None, metadata=meta)


def _allowed(meta: dict) -> str:
    if meta.get("choices") is not None:
        return "one of " + ", ".join(map(str, meta["choices"]))
    parts = [f"{op} {meta[k]}" for k, op in (("gt", ">"), ("ge", ">="), ("lt", "<"), ("le", "<=")) if meta.get(k) is not None]
    text = " and ".join(parts) if parts else "a finite number"
    return text + (f" ({meta['unit']})" if meta.get("unit") else "")


def _check_value(key: str, value: Any, meta: dict) -> None:
    if value is None:
        return
    values = list(value) if isinstance(value, (list, tuple, ListConfig)) else [value]
    for v in values:
        if meta.get("choices") is not None:
            if v not in meta["choices"]:
                raise ConfigError(f"{key}={value!r} is not allowed: must be {_allowed(meta)}")
            continue
        if isinstance(v, bool) or not isinstance(v, (int, float)):
            continue
        bad = not math.isfinite(v)
        bad |= meta.get("gt") is not None and not v > meta["gt"]
        bad |= meta.get("ge") is not None and not v >= meta["ge"]
        bad |= meta.get("lt") is not None and not v < meta["lt"]
        bad |= meta.get("le") is not None and not v <= meta["le"]
        if bad:
            raise ConfigError(f"{key}={value!r} is not allowed: must be {_allowed(meta)}")


def check_across(cfg: DictConfig) -> None:
    """Bounds that join two groups."""
    check_trained_run(cfg)
    if "simulator" in cfg and "task" in cfg and cfg.simulator.latency_steps >= cfg.task.max_steps:
        raise ConfigError(f"simulator.latency_steps={cfg.simulator.latency_steps} is not allowed: must be < "
                          f"task.max_steps={cfg.task.max_steps} (a command would never arrive within the episode)")


def validate(cfg: DictConfig, prefix: str = "") -> None:
    """Check every schema-typed node of `cfg` (recursively); raise ConfigError on the first bad value."""
    if not prefix:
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


def _order(node: DictConfig, key: str, low: str, high: str) -> None:
    if not node[low] <= node[high]:
        raise ConfigError(
            f"{key}.{low}={node[low]!r} is not allowed: must be <= {key}.{high}={node[high]!r}"
        )


# --------------------------------------------------------------------------- simulator
@dataclass
class SimulatorSchema:
    _target_: str = "micropush.sim.simulator.Simulator"
    # upper bounds keep memory and time sane: each is far beyond any physical setting
    dt: float = _v(gt=0, le=1.0, unit="s")
    n_sub: int = _v(ge=1, le=1000)
    half_extent: float = _v(gt=0, le=1e5, unit="px")
    robot_radius: float = _v(gt=0, unit="px")
    cell_radius: float = _v(gt=0, unit="px")
    v_max: float = _v(gt=0, unit="px/s")
    envelope_eps: float = _v(gt=0, unit="px/s")
    k_f: float = _v(gt=0, unit="px/s per Hz")
    gain_factor: float = _v(gt=0)
    tau_act: float = _v(ge=0, unit="s")
    mobility_ratio: float = _v(gt=0)
    flow_coupling_robot: float = _v(ge=0)
    flow_coupling_cell: float = _v(ge=0)
    diffusion_robot: float = _v(ge=0, unit="px^2/s")
    diffusion_cell: float = _v(ge=0, unit="px^2/s")
    near_field_gap: float = _v(ge=0, unit="px")
    lubrication_length: float = _v(gt=0, unit="px")
    touch_gap: float = _v(ge=0, unit="px")
    mu_static: float = _v(ge=0)
    mu_kinetic: float = _v(ge=0)
    contact_gap: float = _v(ge=0, unit="px")
    position_noise: float = _v(ge=0, unit="px")
    velocity_filter_tau: float = _v(ge=0, unit="s")
    latency_steps: int = _v(ge=0, le=10000, unit="steps")  # and below task.max_steps (check_across)

    @staticmethod
    def cross_check(node: DictConfig, key: str) -> None:
        _order(node, key, "touch_gap", "near_field_gap")
        _order(node, key, "mu_kinetic", "mu_static")


# --------------------------------------------------------------------------- flow
@dataclass
class ChannelSchema:
    _target_: str = MISSING
    half_width: float = _v(gt=0, unit="px")
    centreline_y: float = _v(unit="px")
    axis_deg: float = _v(unit="deg")
    scale: float = _v(ge=0)


@dataclass
class NoFlowSchema(ChannelSchema):
    _target_: str = "micropush.sim.flow.NoFlow"


@dataclass
class ConstantFlowSchema(ChannelSchema):
    _target_: str = "micropush.sim.flow.ConstantFlow"
    speed: float = _v(unit="px/s")


@dataclass
class PoiseuilleFlowSchema(ChannelSchema):
    _target_: str = "micropush.sim.flow.PoiseuilleFlow"
    u_min: float = _v(unit="px/s")
    u_max: float = _v(unit="px/s")
    tau: float = _v(gt=0, unit="s")
    sigma: float = _v(ge=0, unit="px/s per sqrt(s)")

    @staticmethod
    def cross_check(node: DictConfig, key: str) -> None:
        _order(node, key, "u_min", "u_max")


@dataclass
class TurningPoiseuilleFlowSchema(PoiseuilleFlowSchema):
    _target_: str = "micropush.sim.flow.TurningPoiseuilleFlow"
    angle_range_deg: float = _v(ge=0, le=180, unit="deg")
    angle_tau: float = _v(gt=0, unit="s")
    angle_sigma: float = _v(ge=0, unit="deg per sqrt(s)")


# --------------------------------------------------------------------------- curve
@dataclass
class CircleSchema:
    _target_: str = "micropush.task.curves.circle"
    n_waypoints: int = _v(ge=3, le=100_000)
    radius: float = _v(gt=0, unit="px")


@dataclass
class CloverSchema:
    _target_: str = "micropush.task.curves.clover"
    n_waypoints: int = _v(ge=3, le=100_000)
    a: float = _v(gt=0, unit="px")
    b: float = _v(gt=0, unit="px")


@dataclass
class SquareSchema:
    _target_: str = "micropush.task.curves.square"
    n_waypoints: int = _v(ge=3, le=100_000)
    side: float = _v(gt=0, unit="px")


@dataclass
class EllipseSchema:
    _target_: str = "micropush.task.curves.ellipse"
    n_waypoints: int = _v(ge=3, le=100_000)
    a: float = _v(gt=0, unit="px")
    b: float = _v(gt=0, unit="px")


@dataclass
class LemniscateSchema:
    _target_: str = "micropush.task.curves.lemniscate"
    n_waypoints: int = _v(ge=3, le=100_000)
    a: float = _v(gt=0, unit="px")


@dataclass
class RoseSchema:
    _target_: str = "micropush.task.curves.rose"
    n_waypoints: int = _v(ge=3, le=100_000)
    petals: int = _v(ge=2)
    radius: float = _v(gt=0, unit="px")
    inner: float = _v(gt=0, lt=1)


@dataclass
class RoundedPolygonSchema:
    _target_: str = "micropush.task.curves.rounded_polygon"
    n_waypoints: int = _v(ge=3, le=100_000)
    sides: int = _v(ge=3)
    radius: float = _v(gt=0, unit="px")
    corner_radius: float = _v(ge=0, unit="px")


@dataclass
class FileCurveSchema:
    _target_: str = "micropush.task.curves.from_file"
    path: str = MISSING
    n_waypoints: int = _v(ge=3, le=100_000)
    units: str = _v(choices=("px", "um"))
    closed: bool = MISSING
    centre: bool = MISSING
    fit: Optional[float] = _opt(gt=0, unit="px")


# --------------------------------------------------------------------------- task
@dataclass
class TaskSchema:
    _target_: str = "micropush.task.pushing.PushingTask"
    reach_radius: float = _v(gt=0, unit="px")
    max_cte: float = _v(gt=0, unit="px")
    max_steps: int = _v(ge=1, le=1_000_000)
    spawn_gap: float = _v(ge=0, unit="px")
    randomize: bool = MISSING
    centre_jitter: float = _v(ge=0, unit="px")
    scale_range: List[float] = _v(gt=0)
    pose_jitter: float = _v(ge=0, unit="px")
    angle_jitter_deg: float = _v(ge=0, unit="deg")
    plant_ranges: Optional[PlantRangesSchema] = None  # plant draws at every reset (null: none; training: train.randomize)

    @staticmethod
    def cross_check(node: DictConfig, key: str) -> None:
        if len(node.scale_range) != 2 or not node.scale_range[0] <= node.scale_range[1]:
            raise ConfigError(f"{key}.scale_range={list(node.scale_range)!r} is not allowed: must be [low, high] with low <= high")


# --------------------------------------------------------------------------- controllers
@dataclass
class NominalModelSchema:
    """controller.model: what the controller believes where it differs from the plant; null takes
    the plant's value (simulator.* and the flow's channel)."""

    robot_radius: Optional[float] = _opt(gt=0, unit="px")
    cell_radius: Optional[float] = _opt(gt=0, unit="px")
    v_max: Optional[float] = _opt(gt=0, unit="px/s")
    dt: Optional[float] = _opt(gt=0, unit="s")
    mobility_ratio: Optional[float] = _opt(gt=0)
    flow_coupling_robot: Optional[float] = _opt(ge=0)
    flow_coupling_cell: Optional[float] = _opt(ge=0)
    half_width: Optional[float] = _opt(gt=0, unit="px")
    centreline_y: Optional[float] = _opt(unit="px")
    axis_deg: Optional[float] = _opt(unit="deg")


@dataclass
class PIDSchema:
    _target_: str = "micropush.control.pid.PIDController"
    model: NominalModelSchema = field(default_factory=NominalModelSchema)
    v_push: float = _v(ge=0, unit="px/s")
    kp: float = _v(ge=0, unit="1/s")
    ki: float = _v(ge=0, unit="1/s^2")
    kd: float = _v(ge=0)
    integral_limit: float = _v(ge=0, unit="px s")
    gate_deg: float = _v(gt=0, le=180, unit="deg")
    orbit_angle_deg: float = _v(gt=0, le=180, unit="deg")
    clearance: float = _v(ge=0, unit="px")
    orbit_gain: float = _v(gt=0, unit="1/s")
    orbit_step_deg: float = _v(gt=0, le=180, unit="deg")


@dataclass
class MPCSchema:
    _target_: str = "micropush.control.mpc.MPCController"
    _partial_: bool = False   # true under controller=resrl: the residual controller builds it with its model
    model: NominalModelSchema = field(default_factory=NominalModelSchema)
    horizon: int = _v(ge=1)
    model_dt: float = _v(gt=0, unit="s")
    weight_cell: float = _v(ge=0)
    weight_robot: float = _v(ge=0)
    weight_effort: float = _v(gt=0)
    weight_smooth: float = _v(ge=0)
    v_ref: float = _v(ge=0, unit="px/s")
    path_points: int = _v(ge=1)
    aim_distance: float = _v(ge=0, unit="px")
    return_gain: float = _v(gt=0, unit="1/s")
    gate_deg: float = _v(gt=0, le=180, unit="deg")
    orbit_angle_deg: float = _v(gt=0, le=180, unit="deg")
    clearance: float = _v(ge=0, unit="px")
    orbit_step_deg: float = _v(gt=0, le=180, unit="deg")
    contact_gap: float = _v(ge=0, unit="px")
    flow_model: str = _v(choices=("none", "measured"))
    fast_path: bool = MISSING
    solver_max_iter: int = _v(ge=1)
    solver_tol: float = _v(gt=0)


@dataclass
class ResRLSchema:
    _target_: str = "micropush.control.resrl.ResidualMPCController"
    mpc: MPCSchema = MISSING
    model: NominalModelSchema = field(default_factory=NominalModelSchema)
    alpha: float = _v(ge=0, le=1)
    policy: str = MISSING
    gate: bool = MISSING
    observe_flow: bool = MISSING
    unrecorded_policy: bool = MISSING

    @staticmethod
    def cross_check(node: DictConfig, key: str) -> None:
        for name, value in node.mpc.model.items():
            if value is not None:
                raise ConfigError(f"{key}.mpc.model.{name}={value!r} is not allowed: under controller=resrl the MPC uses "
                                  f"{key}.model (set {key}.model.{name} instead)")


# --------------------------------------------------------------------------- training
@dataclass
class PlantRangesSchema:
    """train.randomize: [low, high] per plant quantity, drawn uniformly at each training reset
    (latency: an integer in [low, high]); [1, 1] / [0, 0] leave the plant as configured."""

    flow_scale: List[float] = _v(ge=0)
    latency_steps: List[int] = _v(ge=0, unit="steps")
    gain_factor: List[float] = _v(gt=0)

    @staticmethod
    def cross_check(node: DictConfig, key: str) -> None:
        for name in ("flow_scale", "latency_steps", "gain_factor"):
            r = list(node[name])
            if len(r) != 2 or not r[0] <= r[1]:
                raise ConfigError(f"{key}.{name}={r!r} is not allowed: must be [low, high] with low <= high")


@dataclass
class ValidationCellSchema:
    """One fixed validation condition: a built-in curve at its defaults and a flow scale."""

    curve: str = _v(choices=VALIDATION_CURVES)
    flow_scale: float = _v(ge=0)


@dataclass
class ValidationSchema:
    """train.validation: the policy paired against the MPC alone (micropush.learn.validation)."""

    every: int = _v(ge=1, unit="env steps")
    seed: int = _v(ge=20)  # the test seeds 0-19 are never validated on
    episodes: int = _v(ge=2, le=1000)
    n_resamples: int = _v(ge=100, le=100000)
    cells: List[ValidationCellSchema] = MISSING

    @staticmethod
    def cross_check(node: DictConfig, key: str) -> None:
        if len(node.cells) == 0:
            raise ConfigError(f"{key}.cells=[] is not allowed: must list at least one {{curve, flow_scale}}")
        for i, cell in enumerate(node.cells):
            for f in dataclasses.fields(ValidationCellSchema):
                _check_value(f"{key}.cells[{i}].{f.name}", cell[f.name], f.metadata)


@dataclass
class TrainSchema:
    total_steps: int = _v(ge=1, le=1_000_000_000)
    learning_starts: int = _v(ge=0)
    batch_size: int = _v(ge=1, le=65536)
    buffer_size: int = _v(ge=1, le=100_000_000)
    gamma: float = _v(ge=0, le=1)
    tau: float = _v(gt=0, le=1)
    lr: float = _v(gt=0)
    updates_per_step: int = _v(ge=0, le=1000)
    update_every: int = _v(ge=1, unit="env steps")
    hidden: List[int] = _v(ge=1, le=8192)
    validation: ValidationSchema = MISSING
    checkpoint_every: int = _v(ge=1)
    reward_norm: bool = MISSING
    loss: str = _v(choices=["fused", "torchrl"])
    precision: str = _v(choices=["fp32", "bf16"])
    threads: int = _v(ge=1)
    seed: int = _v(ge=0)
    resume: bool = MISSING
    progress: bool = MISSING
    final_eval: bool = MISSING
    dir: str = MISSING
    randomize: PlantRangesSchema = MISSING


# --------------------------------------------------------------------------- reward
@dataclass
class RewardSchema:
    _target_: str = "micropush.learn.reward.RewardWeights"
    progress: float = _v(ge=0, unit="per px")
    waypoint: float = _v(ge=0, unit="per waypoint")
    track: float = _v(ge=0, unit="per px")
    time: float = _v(ge=0, unit="per step")
    residual: float = _v(ge=0)
    residual_smooth: float = _v(ge=0)
    success: float = _v(ge=0)
    failure: float = _v(ge=0)


# --------------------------------------------------------------------------- logger
@dataclass
class NoLoggerSchema:
    _target_: Optional[str] = None


@dataclass
class CSVLoggerSchema:
    _target_: str = "torchrl.record.loggers.csv.CSVLogger"
    exp_name: str = MISSING                 # the folder under log_dir
    log_dir: Optional[str] = None           # None: the run's directory (a training's train.dir)


@dataclass
class TensorboardLoggerSchema:
    _target_: str = "torchrl.record.loggers.tensorboard.TensorboardLogger"
    exp_name: Optional[str] = None          # None: the run directory's name
    log_dir: str = MISSING


@dataclass
class MLflowLoggerSchema:
    _target_: str = "torchrl.record.loggers.mlflow.MLFlowLogger"
    exp_name: str = MISSING                 # the MLflow experiment; each run is named for its directory
    tracking_uri: str = MISSING
    artifact_location: Optional[str] = None


# --------------------------------------------------------------------------- stress
STRESS_AXES = ("nominal", "flow_scale", "constant_flow", "turning_flow", "latency", "gain", "noise", "cell_radius",
               "friction")


@dataclass
class StressSchema:
    """Which stress a row ran under: the robustness and stress studies' axis and its level (the
    stress's own unit: x the flow, px/s, steps, px, x nominal); the plant values it changes are
    set by its group file, and checked by their own schemas."""
    axis: str = _v(choices=STRESS_AXES)
    level: float = _v()


# --------------------------------------------------------------------------- variant, contender
@dataclass
class VariantSchema:
    """A stress-trained run (conf/variant/<name>.yaml, experiment=stress_training). A trained run has
    one name, `stress_<name>`: its train.dir is runs/train/stress_<name>, and its contender
    (conf/contender/stress_<name>.yaml) runs the policy shipped under that name."""
    name: str = _v()    # the file's name: lower-case letters, digits and _
    about: str = _v()   # what the run changes, in a line

    @staticmethod
    def cross_check(node: DictConfig, key: str) -> None:
        _check_name(node, key)


@dataclass
class ContenderSchema:
    """A controller of the stress study (conf/contender/<name>.yaml): a classical one, or a
    variant's trained run from its shipped copy (then its name is the run's, stress_<variant>)."""
    name: str = _v()
    about: str = _v()

    @staticmethod
    def cross_check(node: DictConfig, key: str) -> None:
        _check_name(node, key)


def _check_name(node: DictConfig, key: str) -> None:
    import re

    if not re.fullmatch(r"[a-z0-9_]+", str(node.name)):
        raise ConfigError(f"{key}.name={node.name!r} is not allowed: must be lower-case letters, digits and _")


def trained_run_name(variant: str) -> str:
    """The one name of a variant's trained run: its train.dir's, its contender's and its policy's."""
    return f"stress_{variant}"


def check_trained_run(cfg: DictConfig) -> None:
    """A variant's run keeps its one name: train.dir, and the contender and the policy it runs."""
    variant = cfg.get("variant")
    if not isinstance(variant, DictConfig) or OmegaConf.get_type(variant) is not VariantSchema:
        return
    run = trained_run_name(variant.name)
    if cfg.train.dir != f"runs/train/{run}":
        raise ConfigError(f"train.dir={cfg.train.dir!r} is not allowed with variant {variant.name}: its run is "
                          f"named {run} (train.dir runs/train/{run})")
    contender = cfg.get("contender")
    if isinstance(contender, DictConfig) and OmegaConf.get_type(contender) is ContenderSchema:
        for key, value in (("contender.name", contender.name), ("controller.policy", cfg.controller.policy)):
            if value != run:
                raise ConfigError(f"{key}={value!r} is not allowed with variant {variant.name}: its run is named {run}")


# --------------------------------------------------------------------------- eval
@dataclass
class EvalSchema:
    episodes: int = _v(ge=1, le=1_000_000)
    seed: int = _v(ge=0, lt=2**31)
    workers: int = _v(ge=1, le=256)
    trace: bool = MISSING
    progress: bool = MISSING
    resume: bool = MISSING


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
        ("controller", "pid", PIDSchema),
        ("controller", "mpc", MPCSchema),
        ("controller", "resrl", ResRLSchema),
        ("train", "default", TrainSchema),
        ("reward", "paper", RewardSchema),
        ("eval", "default", EvalSchema),
        ("stress", "default", StressSchema),
        ("variant", "default", VariantSchema),
        ("contender", "default", ContenderSchema),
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
