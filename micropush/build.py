"""Build the task and controller of a composed config with `hydra.utils.instantiate`.

The config group file is the plug-in: whatever `_target_` it names is built, with no registry.
The controller gets its nominal model (`nominal_model`): the plant's values from `simulator.*`
and the flow's channel, where `controller.model.*` does not set its own belief.
`Builder` holds a plain-container copy of the config so worker processes can rebuild it.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from hydra.utils import instantiate
from omegaconf import DictConfig, OmegaConf

from micropush.control.base import Controller
from micropush.control.model import NominalModel
from micropush.task.pushing import PushingTask

if TYPE_CHECKING:  # imported by instantiate where a config names it: a PID run needs no cvxpy
    from micropush.control.mpc import MPCController


def control_step(cfg: DictConfig) -> dict:
    """The plant's control interval where the sensing sets it: a camera below the control rate
    makes its frame interval the control step, with as many physics substeps as keep the substep
    length, and the episode's step limit as many steps as keep its time limit. {} otherwise."""
    sensing = cfg.get("sensing")
    if sensing is None or sensing.get("frame_rate") is None:
        return {}
    dt, rate = float(cfg.simulator.dt), float(sensing.frame_rate)
    if rate * dt > 1.0 + 1e-9:
        raise ValueError(f"sensing.frame_rate={rate:g} is not allowed: it must be at most the control rate "
                         f"1/simulator.dt = {1.0 / dt:g} Hz (a frame is one control step)")
    if rate * dt > 1.0 - 1e-9:
        return {}
    frame = 1.0 / rate
    from micropush.sim.simulator import substeps_for

    return {"dt": frame, "n_sub": substeps_for(frame, dt, int(cfg.simulator.n_sub)),
            "max_steps": max(1, round(cfg.task.max_steps * dt / frame))}


def check_sensing(cfg: DictConfig) -> None:
    """A camera that cannot see the task (one-line ValueError): the workspace inside the field of
    view, the crop inside it and larger than the cell."""
    sensing = cfg.get("sensing")
    if sensing is None or sensing.get("microscope") is None:
        return
    control_step(cfg)
    ms, sim = sensing.microscope, cfg.simulator
    from micropush.sensing.tracker import min_crop
    from micropush.units import UM_PER_PX

    scale = UM_PER_PX / float(ms.px_size)
    need = 2.0 * float(sim.half_extent) * scale
    if not need <= min(ms.width, ms.height):
        raise ValueError(f"sensing.microscope.width={ms.width} and height={ms.height} are not allowed with simulator."
                         f"half_extent={sim.half_extent:g} and px_size={ms.px_size:g}: the workspace is {need:.0f} image "
                         "px across and must fit inside the field of view")
    need = min_crop(float(sim.cell_radius) * scale, float(ms.psf_sigma))
    if not need <= sensing.crop <= min(ms.width, ms.height):
        raise ValueError(f"sensing.crop={sensing.crop} is not allowed with simulator.cell_radius={sim.cell_radius:g}: "
                         f"it must hold the blurred cell ({need:.0f} image px or more) and fit the field of view "
                         f"({min(ms.width, ms.height)} px)")


def build_task(cfg: DictConfig, curve: DictConfig | None = None, **overrides: Any) -> PushingTask:
    """The task of `cfg`; `curve`: another curve node than cfg.curve (the training's validation)."""
    curve = cfg.curve if curve is None else curve
    flow = instantiate(cfg.flow)
    check_sensing(cfg)
    step = control_step(cfg)
    sensing = instantiate(cfg.sensing) if cfg.get("sensing") is not None and cfg.sensing.get("_target_") else None
    sim = instantiate(cfg.simulator, flow=flow, sensing=sensing, predictor=build_predictor(cfg), observer=build_observer(cfg),
                      **{k: v for k, v in step.items() if k != "max_steps"})
    waypoints = instantiate(curve)
    check_in_workspace(waypoints, cfg, curve)
    closed = bool(curve.get("closed", True))  # only a file curve can be open
    if "max_steps" in step:
        overrides = {"max_steps": step["max_steps"], **overrides}
    return instantiate(cfg.task, simulator=sim, waypoints=waypoints, closed=closed, **overrides)


def plant_substeps(cfg: DictConfig) -> int:
    """The plant's physics substeps per control step (the camera's frame where it sets the step)."""
    return int(control_step(cfg).get("n_sub", cfg.simulator.n_sub))


def build_predictor(cfg: DictConfig, model: NominalModel | None = None):
    """The delay predictor of `cfg.sensing.predict` (None where it is off), on the controller's
    nominal model (`model`, else the run's): its radii, push weights and, with
    `sensing.predict_drift=measured`, its flow drift on the robot."""
    sensing = cfg.get("sensing")
    if sensing is None or not sensing.get("predict", False):
        return None
    from micropush.sensing.predictor import DelayPredictor

    model = nominal_model(cfg) if model is None else model
    drift = model.robot_drift if sensing.get("predict_drift", "none") == "measured" else None
    controller = cfg.controller.get("mpc", cfg.controller)  # a residual's nominal MPC
    actuator = not bool(controller.get("delay_aware", False))  # else the MPC holds its own pending commands
    return DelayPredictor(model.contact_distance, float(cfg.simulator.touch_gap), model.weights, model.tau_act,
                          plant_substeps(cfg), drift, actuator=actuator)


def build_observer(cfg: DictConfig, model: NominalModel | None = None):
    """The drift observer of `cfg.sensing.observe_drift` (None where it is off), on the controller's
    nominal model (`model`, else the run's): its channel, couplings, push weights and lag."""
    sensing = cfg.get("sensing")
    if sensing is None or not sensing.get("observe_drift", False):
        return None
    from micropush.sensing.observer import DriftObserver

    model = nominal_model(cfg) if model is None else model
    return DriftObserver(model.channel, model.flow_coupling_robot, model.flow_coupling_cell, model.weights,
                         model.tau_act, plant_substeps(cfg), float(sensing.observer_tau))


# a curve must be this many reach radii across (its larger half-size): smaller, and its laps are won
# by standing still
MIN_SIZE_IN_REACH = 4.0


def check_in_workspace(waypoints, cfg: DictConfig, curve: DictConfig | None = None) -> None:
    """The task cannot be won trivially and fits the walls (one-line ValueError naming the key,
    or the file of a file curve): the waypoints are finite; the reach radius is below the spacing
    of consecutive waypoints and the curve is MIN_SIZE_IN_REACH reach radii across, at the smallest
    scale of a randomised reset; the cell on any waypoint with the robot behind it fits inside the
    walls, at the largest scale and centre offset of a randomised reset. Written so that a NaN
    fails every test."""
    import numpy as np

    curve = cfg.curve if curve is None else curve
    name = f"curve.path={str(curve.path)!r}" if "path" in curve else "curve"
    w = np.asarray(waypoints, dtype=float)
    if w.ndim != 2 or w.shape[1] != 2 or len(w) < 3 or not np.isfinite(w).all():
        raise ValueError(f"{name} is not allowed: its waypoints must be at least 3 finite (x, y) points")
    task, sim = cfg.task, cfg.simulator
    randomize = bool(task.randomize)
    low, high = (float(task.scale_range[0]), float(task.scale_range[1])) if randomize else (1.0, 1.0)
    closed = bool(curve.get("closed", True))
    steps = np.diff(np.vstack([w, w[:1]]) if closed else w, axis=0)
    spacing = float(np.hypot(steps[:, 0], steps[:, 1]).min()) * low
    r = float(task.reach_radius)
    if not r < spacing:
        raise ValueError(f"task.reach_radius={r:g} is not allowed with this {name}: it must be below the spacing of "
                         f"consecutive waypoints ({spacing:.3g} px{' at the smallest reset scale' if randomize else ''}), "
                         "or one step reaches several")
    size = float((w.max(axis=0) - w.min(axis=0)).max()) / 2 * low
    if not size >= MIN_SIZE_IN_REACH * r:
        raise ValueError(f"{name} is not allowed: it is {size:.3g} px across (half-size), less than "
                         f"{MIN_SIZE_IN_REACH:g} reach radii (task.reach_radius={r:g}); a lap of it is won standing still")
    room = sim.half_extent - sim.cell_radius - 2.0 * sim.robot_radius - task.spawn_gap
    if not room > 0:
        raise ValueError(f"simulator.robot_radius={sim.robot_radius:g} is not allowed with simulator.cell_radius="
                         f"{sim.cell_radius:g}, task.spawn_gap={task.spawn_gap:g} and simulator.half_extent="
                         f"{sim.half_extent:g}: the cell with the robot behind it does not fit inside the walls")
    jitter = float(task.centre_jitter) * np.sqrt(2.0) if randomize else 0.0
    reach = float(np.abs(w).max()) * high + jitter
    if not reach <= room:
        where = " at the largest reset scale and centre offset (task.scale_range, task.centre_jitter)" if randomize else ""
        raise ValueError(f"{name} is not allowed: it reaches {reach:.1f} px from the centre{where}, beyond the "
                         f"{room:.1f} px the workspace leaves (half_extent {sim.half_extent:g} - cell radius - robot "
                         "diameter - spawn gap); scale it down (curve.fit for a file)")


def nominal_model(cfg: DictConfig) -> NominalModel:
    """What the controller of `cfg` believes: the plant as configured, overridden by controller.model.*."""
    beliefs = OmegaConf.to_container(cfg.controller.model, resolve=True) if "model" in cfg.controller else {}
    step = control_step(cfg)
    if "dt" in step and beliefs.get("dt") is None:
        beliefs["dt"] = step["dt"]  # the controller runs at the camera's frame rate
    return NominalModel.from_plant(cfg.simulator, cfg.flow, **beliefs)


def build_controller(cfg: DictConfig) -> Controller:
    # built as a partial and then called: the model is an object, and instantiate's kwargs are
    # merged into the (typed) config first, which would turn a dataclass into a config node
    return instantiate(cfg.controller, _partial_=True)(model=nominal_model(cfg))


def build_nominal_mpc(cfg: DictConfig) -> "MPCController":
    """The nominal MPC inside controller=resrl, with the same nominal model (for training)."""
    return instantiate(cfg.controller.mpc, _partial_=True)(model=nominal_model(cfg))


class Builder:
    """A picklable `make()` for `micropush.rollout.iter_episodes`."""

    def __init__(self, cfg: DictConfig):
        self.container = OmegaConf.to_container(cfg, resolve=True)

    def __call__(self) -> tuple[PushingTask, Controller]:
        cfg = OmegaConf.create(self.container)
        return build_task(cfg), build_controller(cfg)
