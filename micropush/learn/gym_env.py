"""A Gymnasium view of `ResidualPushEnv`, for Stable-Baselines3 and other Gymnasium users.

Same dynamics, observation, reward and termination as the TorchRL environment (it calls its
`step_numpy`); requires the optional `gymnasium` package.
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np

from micropush.learn.env import ResidualPushEnv


class GymResidualPushEnv(gym.Env):
    metadata = {"render_modes": []}

    def __init__(self, env: ResidualPushEnv):
        self.env = env
        self.observation_space = gym.spaces.Box(-np.inf, np.inf, shape=(env.obs_dim,), dtype=np.float32)
        self.action_space = gym.spaces.Box(-1.0, 1.0, shape=(2,), dtype=np.float32)

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        if seed is not None:
            self.env.seed_episodes(seed)
        td = self.env.reset()
        return td["observation"].numpy(), {}

    def step(self, action):
        obs, r, term, trunc = self.env.step_numpy(np.asarray(action, dtype=float))
        return obs, r, term, trunc, {"outcome": self.env.info.get("outcome", "")}
