"""The plant: simulator, flow, curve and task schemas (px, px/s, s)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, List, Optional

from omegaconf import MISSING, DictConfig

from micropush.schema.fields import ConfigError, _opt, _order, _v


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
    # {freq_hz: [...], speed_px_s: [...]}: a calibrated monotone speed-frequency table in place of k_f
    speed_map: Optional[Any] = None

    @staticmethod
    def cross_check(node: DictConfig, key: str) -> None:
        _order(node, key, "touch_gap", "near_field_gap")
        _order(node, key, "mu_kinetic", "mu_static")
        if node.get("speed_map") is not None:
            from micropush.sim.actuation import SpeedMap

            m = node.speed_map
            if not hasattr(m, "keys") or set(m.keys()) != {"freq_hz", "speed_px_s"}:
                raise ConfigError(f"{key}.speed_map is not allowed: it is {{freq_hz: [...], speed_px_s: [...]}}")
            try:
                top = SpeedMap(list(m.freq_hz), list(m.speed_px_s), f"{key}.speed_map").top_speed
            except (ValueError, TypeError) as e:
                raise ConfigError(str(e)) from None
            if float(node.v_max) > top:
                raise ConfigError(f"{key}.v_max={node.v_max} is not allowed with {key}.speed_map: above its top speed "
                                  f"{top:g} px/s")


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
    petals: int = _v(ge=2, le=100)
    radius: float = _v(gt=0, unit="px")
    inner: float = _v(gt=0, lt=1)


@dataclass
class RoundedPolygonSchema:
    _target_: str = "micropush.task.curves.rounded_polygon"
    n_waypoints: int = _v(ge=3, le=100_000)
    sides: int = _v(ge=3, le=1000)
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
class PlantRangesSchema:
    """train.randomize: [low, high] per plant quantity, drawn uniformly at each training reset
    (latency: an integer in [low, high]); [1, 1] / [0, 0] leave the plant as configured."""

    flow_scale: List[float] = _v(ge=0)
    latency_steps: List[int] = _v(ge=0, le=10000, unit="steps")  # and below task.max_steps (check_across)
    gain_factor: List[float] = _v(gt=0)

    @staticmethod
    def cross_check(node: DictConfig, key: str) -> None:
        for name in ("flow_scale", "latency_steps", "gain_factor"):
            r = list(node[name])
            if len(r) != 2 or not r[0] <= r[1]:
                raise ConfigError(f"{key}.{name}={r!r} is not allowed: must be [low, high] with low <= high")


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
    judge: str = _v(choices=("truth", "seen"))  # progress and failure on the true cell position, or the seen one (a rig's)

    @staticmethod
    def cross_check(node: DictConfig, key: str) -> None:
        if len(node.scale_range) != 2 or not node.scale_range[0] <= node.scale_range[1]:
            raise ConfigError(f"{key}.scale_range={list(node.scale_range)!r} is not allowed: must be [low, high] with low <= high")
