"""The controller interface shared by PID, MPC and ResRL-MPC."""

from __future__ import annotations

from abc import ABC, abstractmethod

import numpy as np

from micropush.task.pushing import TaskObservation


class Controller(ABC):
    """A controller is built once from its config, then reset per episode and stepped.

    `act` returns the planar command u (px/s) before the shared envelope, which the simulator
    applies to every controller alike. After each `act`, `nominal` holds the command of the
    nominal (non-learned) part, `action` the learned part's action in [-1, 1]^2 (zero where
    there is none, or the gate holds it) and `phase` a short label of the controller's mode, for
    the logs.
    """

    def __init__(self) -> None:
        self.nominal = np.zeros(2)
        self.action = np.zeros(2)
        self.phase = ""

    @abstractmethod
    def reset(self, rng: np.random.Generator) -> None:
        """Forget episode state; `rng` is this controller's own stream."""

    @abstractmethod
    def act(self, obs: TaskObservation) -> np.ndarray:
        """Command u (px/s) for the current observation."""

    def episode_stats(self) -> dict:
        """Per-episode counters for episodes.csv (e.g. solver fallbacks)."""
        return {}
