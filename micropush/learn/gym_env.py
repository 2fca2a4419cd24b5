"""A Gymnasium view of `ResidualPushEnv`, for Stable-Baselines3 and other Gymnasium users.

Same dynamics, observation, reward and termination as the TorchRL environment (it calls its
`step_numpy`); requires the optional `gymnasium` package. Registered as
`micropush/ResidualPush-v0`:

    import gymnasium as gym
    import micropush.learn.gym_env  # registers the id
    env = gym.make("micropush/ResidualPush-v0", curve="clover", flow="poiseuille", alpha=0.15)

The keyword arguments are the project's config choices and overrides (`curve`, `flow`,
`alpha`, `randomize` for the training resets, and any `overrides=["flow.scale=2", ...]`), so the
environment is the one `python -m micropush.run mode=train` trains on.
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np

from micropush.learn.env import ResidualPushEnv

ENV_ID = "micropush/ResidualPush-v0"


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


def make(curve: str = "clover", flow: str = "poiseuille", alpha: float = 0.15, randomize: bool = True,
         overrides: list[str] | tuple[str, ...] = (), seed: int = 0) -> GymResidualPushEnv:
    """The residual-learning environment of `controller=resrl curve=<curve> flow=<flow>` with the
    config's plant, nominal MPC and training plant ranges (`train.randomize`): the training job's
    own builder (`micropush.learn.assemble.make_env`). A bad name or value raises a one-line ValueError."""
    from micropush.config import compose_config, one_line
    from micropush.learn.assemble import make_env
    from micropush.schema import ConfigError, validate

    try:
        cfg = compose_config(["controller=resrl", f"curve={curve}", f"flow={flow}", f"controller.alpha={alpha}", *overrides])
        validate(cfg)
    except ConfigError:
        raise
    except Exception as e:  # noqa: BLE001 - Hydra's multi-line composition errors, as one line
        raise ValueError(one_line(e)) from None
    return GymResidualPushEnv(make_env(cfg, randomize=randomize, seed=seed))


if ENV_ID not in gym.registry:
    gym.register(id=ENV_ID, entry_point="micropush.learn.gym_env:make", max_episode_steps=None)
