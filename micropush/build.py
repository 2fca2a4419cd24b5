"""Build the task and controller of a composed config with `hydra.utils.instantiate`.

The config group file is the plug-in: whatever `_target_` it names is built, with no registry.
The controller gets its nominal model (`nominal_model`): the plant's values from `simulator.*`
and the flow's channel, where `controller.model.*` does not set its own belief.
`Builder` holds a plain-container copy of the config so worker processes can rebuild it.
"""

from __future__ import annotations

from typing import Any

from hydra.utils import instantiate
from omegaconf import DictConfig, OmegaConf

from micropush.control.base import Controller
from micropush.control.model import NominalModel
from micropush.control.mpc import MPCController
from micropush.task.pushing import PushingTask


def build_task(cfg: DictConfig, curve: DictConfig | None = None, **overrides: Any) -> PushingTask:
    """The task of `cfg`; `curve`: another curve node than cfg.curve (the training's validation)."""
    curve = cfg.curve if curve is None else curve
    flow = instantiate(cfg.flow)
    sim = instantiate(cfg.simulator, flow=flow)
    waypoints = instantiate(curve)
    check_in_workspace(waypoints, cfg, curve)
    closed = bool(curve.get("closed", True))  # only a file curve can be open
    return instantiate(cfg.task, simulator=sim, waypoints=waypoints, closed=closed, **overrides)


def check_in_workspace(waypoints, cfg: DictConfig, curve: DictConfig | None = None) -> None:
    """The cell on any waypoint with the robot behind it must fit inside the walls (one-line error,
    naming the file of a file curve)."""
    import numpy as np

    curve = cfg.curve if curve is None else curve
    name = f"curve.path={str(curve.path)!r}" if "path" in curve else "curve"

    sim = cfg.simulator
    room = sim.half_extent - sim.cell_radius - 2.0 * sim.robot_radius - cfg.task.spawn_gap
    reach = float(np.abs(np.asarray(waypoints)).max())
    if reach > room:
        raise ValueError(f"{name} is not allowed: it reaches {reach:.1f} px from the centre, beyond the {room:.1f} px the "
                         f"workspace leaves (half_extent {sim.half_extent:g} - cell radius - robot diameter - spawn gap); "
                         "scale it down (curve.fit for a file)")


def nominal_model(cfg: DictConfig) -> NominalModel:
    """What the controller of `cfg` believes: the plant as configured, overridden by controller.model.*."""
    beliefs = OmegaConf.to_container(cfg.controller.model, resolve=True) if "model" in cfg.controller else {}
    return NominalModel.from_plant(cfg.simulator, cfg.flow, **beliefs)


def build_controller(cfg: DictConfig) -> Controller:
    # built as a partial and then called: the model is an object, and instantiate's kwargs are
    # merged into the (typed) config first, which would turn a dataclass into a config node
    return instantiate(cfg.controller, _partial_=True)(model=nominal_model(cfg))


def build_nominal_mpc(cfg: DictConfig) -> MPCController:
    """The nominal MPC inside controller=resrl, with the same nominal model (for training)."""
    return instantiate(cfg.controller.mpc, _partial_=True)(model=nominal_model(cfg))


class Builder:
    """A picklable `make()` for `micropush.rollout.iter_episodes`."""

    def __init__(self, cfg: DictConfig):
        self.container = OmegaConf.to_container(cfg, resolve=True)

    def __call__(self) -> tuple[PushingTask, Controller]:
        cfg = OmegaConf.create(self.container)
        return build_task(cfg), build_controller(cfg)
