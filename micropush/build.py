"""Build the task and controller of a composed config with `hydra.utils.instantiate`.

The config group file is the plug-in: whatever `_target_` it names is built, with no registry.
`Builder` holds a plain-container copy of the config so worker processes can rebuild it.
"""

from __future__ import annotations

from typing import Any

from hydra.utils import instantiate
from omegaconf import DictConfig, OmegaConf

from micropush.control.base import Controller
from micropush.task.pushing import PushingTask


def build_task(cfg: DictConfig, **overrides: Any) -> PushingTask:
    flow = instantiate(cfg.flow)
    sim = instantiate(cfg.simulator, flow=flow)
    waypoints = instantiate(cfg.curve)
    return instantiate(cfg.task, simulator=sim, waypoints=waypoints, **overrides)


def build_controller(cfg: DictConfig) -> Controller:
    return instantiate(cfg.controller)


class Builder:
    """A picklable `make()` for `micropush.evaluate.iter_episodes`."""

    def __init__(self, cfg: DictConfig):
        self.container = OmegaConf.to_container(cfg, resolve=True)

    def __call__(self) -> tuple[PushingTask, Controller]:
        cfg = OmegaConf.create(self.container)
        return build_task(cfg), build_controller(cfg)
