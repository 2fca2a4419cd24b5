"""The TorchRL environment of ResRL-MPC: the simulator and task with the nominal MPC inside.

Each step: the MPC computes u_mpc for the sensed state, the action a in [-1, 1]^2 becomes the
contact-gated residual through the evaluation's own `ResidualMPCController` (its `apply`), the
simulator applies the enveloped command, and the reward of model.md section 8 is computed on the
true state. `terminated` (success or failure) is kept apart from `truncated` (the step budget),
so the critic bootstraps through truncation.
"""

from __future__ import annotations

import numpy as np
import torch
from tensordict import TensorDict, TensorDictBase
from torchrl.data import Bounded, Categorical, Composite, Unbounded
from torchrl.envs import EnvBase

from micropush.control.mpc import MPCController
from micropush.control.residual import obs_dim
from micropush.control.resrl import ResidualMPCController
from micropush.learn.reward import RewardWeights, reward
from micropush.seeding import episode_rngs
from micropush.task.pushing import INVALID, PushingTask


class DivergedError(ValueError):
    """A training that produced a value that is not finite (a state, a loss); one line."""


class ResidualPushEnv(EnvBase):
    """Single (unbatched) environment; float32 observation of 16 (17 with `observe_flow`), action of 2.

    Args:
        task: the pushing task (training resets: `randomize=True`).
        mpc: the nominal controller.
        alpha: residual bound fraction.
        weights: reward coefficients.
        seed: seeds the sequence of episode seeds (see `episode_seed`).
    """

    def __init__(self, task: PushingTask, mpc: MPCController, alpha: float,
                 *, weights: RewardWeights, gate: bool, observe_flow: bool, seed: int = 0):
        super().__init__(device="cpu", batch_size=torch.Size([]))
        self.task, self.mpc = task, mpc
        # the controller evaluation runs, with the learner's action in place of its policy's
        self.controller = ResidualMPCController.around(mpc, alpha=alpha, policy=None, gate=gate, observe_flow=observe_flow)
        self.alpha = float(alpha)
        self.v_max = mpc.model.v_max  # the bound alpha v_max and the observation scale are the controller's belief
        self.weights = weights
        self.gate, self.observe_flow = bool(gate), bool(observe_flow)
        self.obs_dim = obs_dim(self.observe_flow)
        self.observation_spec = Composite(observation=Unbounded(shape=(self.obs_dim,), dtype=torch.float32))
        self.action_spec = Bounded(low=-1.0, high=1.0, shape=(2,), dtype=torch.float32)
        self.reward_spec = Unbounded(shape=(1,), dtype=torch.float32)
        flag = lambda: Categorical(2, shape=(1,), dtype=torch.bool)  # noqa: E731
        self.done_spec = Composite(done=flag(), terminated=flag(), truncated=flag())
        self.seed_episodes(seed)
        self.episode_seed = 0
        self.info: dict = {}

    def seed_episodes(self, seed: int | None) -> None:
        """Start a new stream of episode seeds (what `reset()` draws from)."""
        self._seed_rng = np.random.default_rng(seed)

    @property
    def episode_stream_state(self) -> dict:
        """The state of the episode-seed stream (for checkpoints)."""
        return self._seed_rng.bit_generator.state

    @episode_stream_state.setter
    def episode_stream_state(self, state: dict) -> None:
        self._seed_rng.bit_generator.state = state

    def _set_seed(self, seed: int | None) -> None:  # TorchRL's seeding hook (EnvBase.set_seed)
        self.seed_episodes(seed)

    def _observe(self) -> np.ndarray:
        self._obs = self.task.observe()
        self._u_mpc, self._contact = self.controller.nominal_command(self._obs)
        return self.controller.policy_input(self._obs, self._u_mpc, self._contact)

    def reset_to(self, seed: int) -> TensorDict:
        """Start the episode of a given seed (used by evaluation and by `_reset`)."""
        self.episode_seed = int(seed)
        task_rng, mpc_rng = episode_rngs(self.episode_seed)
        self.task.reset(task_rng)
        self.controller.reset(mpc_rng)
        self._du_prev = np.zeros(2)
        self._d_prev = self.task.tracker.distance(self.task.judged_cell())
        obs = self._observe()
        return TensorDict({
            "observation": torch.from_numpy(obs),
            "done": torch.zeros(1, dtype=torch.bool),
            "terminated": torch.zeros(1, dtype=torch.bool),
            "truncated": torch.zeros(1, dtype=torch.bool),
        }, batch_size=[])

    def _reset(self, tensordict: TensorDictBase | None = None, **kwargs) -> TensorDict:
        return self.reset_to(int(self._seed_rng.integers(2**31)))

    def step_numpy(self, action: np.ndarray) -> tuple[np.ndarray, float, bool, bool]:
        """One step with a numpy action; returns (observation, reward, terminated, truncated)."""
        if not np.isfinite(action).all():  # a NaN would poison the state and every later observation
            raise ValueError(f"action={np.asarray(action).tolist()} is not allowed: must be finite (in [-1, 1]^2)")
        contact = self._contact
        u = self.controller.apply(self._u_mpc, action, contact)
        du = self.controller.residual
        res = self.task.step(u)
        if res.outcome == INVALID:  # no reward can be judged from it: the plant or the command is broken
            raise DivergedError(f"the training's episode (seed {self.episode_seed}) reached a {self.task.invalid} that is "
                             f"not finite at step {self.task.plant.steps}: check the plant (simulator.*, flow.*, "
                             "train.randomize) and the policy's actions")
        sim = self.task.plant
        d_now = res.distance
        r = reward(self.weights, self._d_prev, d_now, res.advances, res.cte, du, self._du_prev, res.outcome, self.v_max)
        self._d_prev, self._du_prev = d_now, du
        self.info = {"outcome": res.outcome, "contact": contact, "u": sim.u_applied, "du": du}
        # the next observation, the terminal one included, carries the MPC's command and contact
        # estimate for that state (the critic bootstraps through a truncation from it)
        obs = self._observe()
        return obs, r, res.terminated, res.truncated

    def _step(self, tensordict: TensorDictBase) -> TensorDict:
        obs, r, term, trunc = self.step_numpy(tensordict["action"].detach().cpu().numpy().astype(float))
        return TensorDict({
            "observation": torch.from_numpy(obs),
            "reward": torch.tensor([r], dtype=torch.float32),
            "done": torch.tensor([term or trunc]),
            "terminated": torch.tensor([term]),
            "truncated": torch.tensor([trunc]),
        }, batch_size=[])
