"""The controllers: PID, MPC (with its nominal model) and ResRL-MPC."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Optional

from omegaconf import MISSING, DictConfig

from micropush.schema.fields import ConfigError, _opt, _v


# --------------------------------------------------------------------------- controllers
@dataclass
class NominalModelSchema:
    """controller.model: what the controller believes where it differs from the plant; null takes
    the plant's value (simulator.* and the flow's channel)."""

    robot_radius: Optional[float] = _opt(gt=0, unit="px")
    cell_radius: Optional[float] = _opt(gt=0, unit="px")
    v_max: Optional[float] = _opt(gt=0, unit="px/s")
    dt: Optional[float] = _opt(gt=0, unit="s")
    tau_act: Optional[float] = _opt(ge=0, le=10, unit="s")
    latency_steps: Optional[int] = _opt(ge=0, le=100, unit="steps")
    mobility_ratio: Optional[float] = _opt(gt=0)
    flow_coupling_robot: Optional[float] = _opt(ge=0)
    flow_coupling_cell: Optional[float] = _opt(ge=0)
    half_width: Optional[float] = _opt(gt=0, unit="px")
    centreline_y: Optional[float] = _opt(unit="px")
    axis_deg: Optional[float] = _opt(unit="deg")


@dataclass
class PIDGainsSchema:
    """The PID's gains: controller=pid's, and controller.fallback of the MPC (the PID it falls back to)."""

    v_push: float = _v(ge=0, unit="px/s")
    kp: float = _v(ge=0, unit="1/s")
    ki: float = _v(ge=0, unit="1/s^2")
    kd: float = _v(ge=0)
    integral_limit: float = _v(ge=0, unit="px s")
    orbit_gain: float = _v(gt=0, unit="1/s")


@dataclass
class PIDSchema(PIDGainsSchema):
    _target_: str = "micropush.control.pid.PIDController"
    model: NominalModelSchema = field(default_factory=NominalModelSchema)
    tuned_dt: float = _v(gt=0, le=10, unit="s")
    gate_deg: float = _v(gt=0, le=180, unit="deg")
    orbit_angle_deg: float = _v(gt=0, le=180, unit="deg")
    clearance: float = _v(ge=0, unit="px")
    orbit_step_deg: float = _v(gt=0, le=180, unit="deg")
    drift_feedforward: bool = False


@dataclass
class ExcitationSchema:
    _target_: str = "micropush.control.excitation.ExcitationController"
    model: NominalModelSchema = field(default_factory=NominalModelSchema)
    hold_s: float = _v(gt=0, unit="s")
    switch_s: float = _v(gt=0, unit="s")
    free_s: float = _v(ge=0, unit="s")
    push_s: float = _v(ge=0, unit="s")
    speed_min: float = _v(ge=0, le=1)
    speed_max: float = _v(ge=0, le=1)
    spread_deg: float = _v(ge=0, le=180, unit="deg")
    push_speed: float = _v(gt=0, le=1)
    offset: float = _v(ge=0, le=1)
    react_s: float = _v(gt=0, unit="s")

    @staticmethod
    def cross_check(node: DictConfig, key: str) -> None:
        if node.speed_min > node.speed_max:
            raise ConfigError(f"{key}.speed_min={node.speed_min:g} is not allowed: must be <= {key}.speed_max="
                              f"{node.speed_max:g}")


@dataclass
class MPCSchema:
    _target_: str = "micropush.control.mpc.MPCController"
    _partial_: bool = False   # true under controller=resrl: the residual controller builds it with its model
    model: NominalModelSchema = field(default_factory=NominalModelSchema)
    tuned_dt: float = _v(gt=0, le=10, unit="s")
    horizon: int = _v(ge=1, le=100, unit="steps")  # the QP grows with it
    model_dt: float = _v(gt=0, unit="s")
    weight_cell: float = _v(ge=0)
    weight_robot: float = _v(ge=0)
    weight_effort: float = _v(gt=0)
    weight_smooth: float = _v(ge=0)
    v_ref: float = _v(ge=0, unit="px/s")
    path_points: int = _v(ge=1, le=100)
    aim_distance: float = _v(ge=0, unit="px")
    return_gain: float = _v(gt=0, unit="1/s")
    gate_deg: float = _v(gt=0, le=180, unit="deg")
    orbit_angle_deg: float = _v(gt=0, le=180, unit="deg")
    clearance: float = _v(ge=0, unit="px")
    orbit_step_deg: float = _v(gt=0, le=180, unit="deg")
    contact_gap: float = _v(ge=0, unit="px")
    flow_model: str = _v(choices=("none", "measured", "observed"))
    fast_path: bool = MISSING
    delay_aware: bool = False
    solver_max_iter: int = _v(ge=1, le=100_000)
    solver_tol: float = _v(gt=0)
    fallback: PIDGainsSchema = field(default_factory=PIDGainsSchema)


@dataclass
class ResRLSchema:
    _target_: str = "micropush.control.resrl.ResidualMPCController"
    mpc: MPCSchema = MISSING
    nominal: str = MISSING  # which MPC `mpc` is: set only by controller/nominal=<option> (run.precheck)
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
