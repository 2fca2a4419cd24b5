"""SAC training of the residual policy (TorchRL's SACLoss), with evaluation, logs and resume.

The losses are TorchRL's `SACLoss`; by default (`loss="fused"`) they are evaluated by
`FusedSACLoss`, which computes the same numbers from the same parameters on plain tensors
(see fused_loss.py), because SACLoss's TensorDict machinery was most of the update's time.

The loop, top to bottom (cleanrl / TorchRL sota-implementations style):

    for each env step:
        act (before `learning_starts` uniform, or residual 0 with warmup=base; then the
            stochastic actor on normalised obs)
        step the environment; store the raw transition; update the normalisers
        after `learning_starts`, every `update_every` steps: `updates_per_step` gradient steps
        the hooks (micropush.learn.hooks), by default:
            every `validation.every` steps: the policy paired against the MPC alone
                (micropush.learn.validation), a row in eval.csv, the policy kept in snapshots/
            every `checkpoint_every` steps: a checkpoint
            at the end: the policy exported as policy.pt

The parts are built by `make_agent`, `make_loss`, `make_optimisers` and `make_buffer` (TorchRL's
sota-implementations style); `SACTrainer` holds them and the loop.

Observations are stored raw and normalised with the running statistics when sampled; rewards are
scaled by the running std of the discounted return (training only). At a checkpoint the
running episode is cut as a time-limit truncation and a fresh one starts, so that a resumed run
replays exactly what an uninterrupted run would have done.
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np
import pandas as pd
import torch
from tensordict import TensorDict
from torchrl.data import LazyTensorStorage, ReplayBuffer
from torchrl.envs.utils import ExplorationType, set_exploration_type
from torchrl.objectives import SACLoss, SoftUpdate
from tqdm import tqdm

from micropush.atomic import write_atomic
from micropush.control.policy_file import ResidualPolicy, save_policy
from micropush.learn import checkpoint, provenance
from micropush.learn.env import DivergedError, ResidualPushEnv
from micropush.learn.fused_loss import FusedSACLoss
from micropush.learn.hooks import Hook, default_hooks
from micropush.learn.networks import make_actor, make_qvalue, policy_from_actor
from micropush.learn.normalize import ObservationNorm, RewardScale
from micropush.learn.validation import Validation
from micropush.schema import TrainSchema
from micropush.sweep_report import in_multirun

REFERENCE = "validation_reference.csv"  # the MPC alone on the validation's episodes


def make_agent(obs_dim: int, hidden: list[int], critic_layernorm: bool = False):
    """The stochastic actor (tanh-normal, action in [-1, 1]^2) and the Q-network."""
    return make_actor(obs_dim, 2, hidden), make_qvalue(obs_dim, 2, hidden, critic_layernorm)


def make_loss(actor, qvalue, action_spec, cfg: TrainSchema):
    """TorchRL's SACLoss (two Q-networks, auto entropy target), the fused evaluation of its losses
    (None with train.loss=torchrl) and the target networks' soft update."""
    if cfg.loss not in ("fused", "torchrl"):
        raise ValueError(f"train.loss={cfg.loss!r}: allowed are 'fused' (default, the same losses on plain tensors) or 'torchrl'")
    if cfg.precision != "fp32" and cfg.loss != "fused":
        raise ValueError(f"train.precision={cfg.precision!r} is not allowed with train.loss={cfg.loss!r}: only the fused loss has it")
    loss = SACLoss(actor, qvalue, num_qvalue_nets=2, loss_function="l2", action_spec=action_spec, alpha_init=1.0,
                   target_entropy="auto")
    loss.make_value_estimator(gamma=cfg.gamma)
    # SACLoss owns every parameter either way; the fused path only computes its losses faster
    fused = FusedSACLoss(loss, cfg.gamma, cfg.precision) if cfg.loss == "fused" else None
    return loss, fused, SoftUpdate(loss, tau=cfg.tau)


def make_optimisers(loss: SACLoss, lr: float):
    """Adam for the actor, the critics and the entropy temperature, in that order."""
    # fused (single-kernel) Adam: the same update rule, a third of the foreach version's time here
    return (torch.optim.Adam(loss.actor_network_params.flatten_keys().values(), lr=lr, fused=True),
            torch.optim.Adam(loss.qvalue_network_params.flatten_keys().values(), lr=lr, fused=True),
            torch.optim.Adam([loss.log_alpha], lr=lr, fused=True))


def make_buffer(cfg: TrainSchema, generator: torch.Generator) -> ReplayBuffer:
    """The replay buffer of raw transitions, sampled with the run's own generator."""
    return ReplayBuffer(storage=LazyTensorStorage(cfg.buffer_size), batch_size=cfg.batch_size, generator=generator)


class SACTrainer:
    """Holds the agent, loss, optimisers and buffer; `train()` runs (or resumes) the loop.

    Args:
        env: training environment (randomised resets).
        cfg: the hyperparameters (`train.*`, e.g. `micropush.config.train_config()`); out_dir: where
            eval.csv, validation.csv, snapshots/, checkpoint/ and policy.pt go.
        meta: config and provenance recorded in the policy's sidecar.
        validation: the paired validation (None: no validation rows or snapshots).
        on_row: called with each new row of eval.csv (the training job mirrors it to its logger).
        hooks: what the loop does besides learning (micropush.learn.hooks); None: validation,
            checkpoint and export (`default_hooks`).
    """

    def __init__(self, env: ResidualPushEnv, cfg: TrainSchema, out_dir: Path, meta: dict | None = None,
                 validation: Validation | None = None, on_row=None, hooks: list[Hook] | None = None):
        self.env, self.cfg, self.validation, self.on_row = env, cfg, validation, on_row
        self.hooks = default_hooks(cfg, validation) if hooks is None else hooks
        self.out = Path(out_dir)
        self.out.mkdir(parents=True, exist_ok=True)
        self.meta = meta or {}
        torch.set_num_threads(cfg.threads)
        seeds = np.random.SeedSequence(cfg.seed).spawn(3)
        self.rng = np.random.default_rng(seeds[0])  # warm-up actions
        env.seed_episodes(int(seeds[1].generate_state(1)[0]))
        torch.manual_seed(int(seeds[2].generate_state(1)[0]))  # network init and policy sampling
        self.sample_gen = torch.Generator().manual_seed(int(seeds[2].generate_state(2)[1]))

        self.actor, self.qvalue = make_agent(env.obs_dim, cfg.hidden, cfg.critic_layernorm)
        self.loss, self.fused, self.target = make_loss(self.actor, self.qvalue, env.action_spec, cfg)
        self.opt_actor, self.opt_critic, self.opt_alpha = make_optimisers(self.loss, cfg.lr)
        self.buffer = make_buffer(cfg, self.sample_gen)
        self.obs_norm = ObservationNorm(env.obs_dim)
        self.rew_scale = RewardScale(cfg.gamma)
        self.step = 0
        self.episodes = 0
        self.updates = 0
        self.wall_s = 0.0  # training wall time up to the last checkpoint, over all resumed segments (s)
        self.cpu_s = 0.0  # the process's CPU time over the same steps (s)
        # one entry per start or resume: from which step, with which code and loss implementation
        self.segments: list[dict] = []
        self.log: list[dict] = []  # eval.csv: one summary row per validation
        self.val_rows: list[dict] = []  # validation.csv: its episodes

    # ------------------------------------------------------------------ persistence
    def save_checkpoint(self) -> None:
        checkpoint.save(self.out / "checkpoint", checkpoint.trainer_state(self),
                        extra=lambda d: self.buffer.dumps(d / "buffer"))

    def restore(self) -> bool:
        state = checkpoint.load(self.out / "checkpoint")
        if state is None:
            return False
        checkpoint.restore_trainer(self, state)
        self.write_log()
        return True

    def write_log(self) -> None:
        if self.log:
            write_atomic(pd.DataFrame(self.log), self.out / "eval.csv")
            write_atomic(pd.DataFrame(self.val_rows), self.out / "validation.csv")

    def policy(self) -> ResidualPolicy:
        return policy_from_actor(self.actor, self.obs_norm.mean, self.obs_norm.var, self.cfg.hidden)

    def export(self, path: Path, final_eval: dict) -> None:
        counters = {"steps": self.step, "updates": self.updates, "episodes": self.episodes, "seed": self.cfg.seed,
                    "wall_s": self.wall_s, "cpu_s": self.cpu_s}
        # building the exported MLP draws torch's RNG: forked, so that exporting changes nothing
        with torch.random.fork_rng(devices=[]):
            save_policy(self.policy(), path, provenance.policy_sidecar(self.meta, self.segments, counters, final_eval))

    def validate(self) -> dict:
        """The paired validation of the current policy: a row in eval.csv, its episodes in
        validation.csv, the policy in snapshots/step_<step>.pt (what the learning-curve study
        evaluates)."""
        with torch.random.fork_rng(devices=[]):
            policy = self.policy()
        if not hasattr(self, "_reference"):  # the MPC alone: deterministic, so run once per process
            self._reference = self.validation.episodes(None)
            write_atomic(pd.DataFrame(self._reference), self.out / REFERENCE)
        episodes = self.validation.episodes(policy)
        row = {"step": self.step, "episodes": self.episodes, "updates": self.updates,
               **self.validation.compare(episodes, self._reference), **self.last_losses,
               "steps_per_s": (self.step - self.start_step) / (time.perf_counter() - self.start_wall)}
        self.log.append(row)
        if self.on_row is not None:
            self.on_row(row)
        self.val_rows += [{"step": self.step, **e} for e in episodes]
        self.write_log()
        self.export(self.out / "snapshots" / f"step_{self.step:07d}.pt", row)
        return row

    # ------------------------------------------------------------------ learning
    def update(self) -> dict:
        batch = self.buffer.sample()
        norm = lambda x: torch.as_tensor(self.obs_norm(x.numpy()), dtype=torch.float32)  # noqa: E731
        r = batch["next", "reward"]
        if self.cfg.reward_norm:
            r = torch.as_tensor(self.rew_scale(r.numpy()), dtype=torch.float32)
        obs, next_obs, term = norm(batch["observation"]), norm(batch["next", "observation"]), batch["next", "terminated"]
        if self.fused is not None:
            losses = self.fused(obs, batch["action"], r, next_obs, term)
        else:
            losses = self.loss(TensorDict({
                "observation": obs, "action": batch["action"],
                "next": {"observation": next_obs, "reward": r, "done": term, "terminated": term},
            }, batch_size=[len(r)]))
        # SACLoss detaches what each term must not train, so one backward serves all three
        for opt in (self.opt_actor, self.opt_critic, self.opt_alpha):
            opt.zero_grad(set_to_none=True)
        (losses["loss_actor"] + losses["loss_qvalue"] + losses["loss_alpha"]).backward()
        for opt in (self.opt_actor, self.opt_critic, self.opt_alpha):
            opt.step()
        self.target.step()
        self.updates += 1
        out = {k: float(v.detach()) for k, v in losses.items() if k.startswith("loss")} | {"alpha": float(losses["alpha"].detach())}
        if not all(np.isfinite(v) for v in out.values()):
            # every later update would learn from it: stop here, with what diverged
            bad = ", ".join(f"{k}={v}" for k, v in out.items() if not np.isfinite(v))
            raise DivergedError(f"the training diverged at update {self.updates} (step {self.step}): {bad}; "
                                f"lower train.lr (now {self.cfg.lr:g}) or check train.*")
        return out

    def act(self, obs: np.ndarray) -> np.ndarray:
        if self.step < self.cfg.learning_starts:
            if self.cfg.warmup == "base":  # the MPC's own transitions: the critic's value anchor
                return np.zeros(2, dtype=np.float32)
            return self.rng.uniform(-1.0, 1.0, size=2).astype(np.float32)
        # the actor's default is its deterministic mode: collection must sample from the policy
        with torch.no_grad(), set_exploration_type(ExplorationType.RANDOM):
            td = TensorDict({"observation": torch.as_tensor(self.obs_norm(obs), dtype=torch.float32)}, [])
            return self.actor(td)["action"].numpy()

    def train(self, evaluate: bool = True) -> dict:
        """Run (or resume) to `total_steps`; `evaluate=False` runs no hooks: no validation,
        checkpoints or export (the throughput benchmark)."""
        cfg = self.cfg
        hooks = self.hooks if evaluate else []
        resumed = cfg.resume and self.restore()
        self.start_wall, self.start_step = time.perf_counter(), self.step
        if self.step < cfg.total_steps:  # a finished run rerun only exports: no new segment
            self.segments.append(provenance.segment(self.step, self.meta, cfg.loss, cfg.precision))
        self.obs = self.env.reset()["observation"].numpy()
        # None: no bar where stderr is not a terminal (logs); none in a multirun, whose sweep reports
        self.bar = tqdm(total=cfg.total_steps, initial=self.step, desc="SAC", unit="step",
                        disable=None if cfg.progress and not in_multirun() else True)
        if resumed:
            self.bar.write(f"resumed from step {self.step} ({len(self.log)} evaluation rows)")
        self.last_losses: dict = {}
        for hook in hooks:
            hook.at_start(self)
        while self.step < cfg.total_steps:
            self.collect()
            if self.step >= cfg.learning_starts and self.step % cfg.update_every == 0:
                for _ in range(cfg.updates_per_step):
                    self.last_losses = self.update()
            self.bar.update(1)
            for hook in hooks:
                hook.after_step(self)
        self.bar.close()
        for hook in hooks:
            hook.at_end(self)
        return self.log[-1] if self.log else {}

    def collect(self) -> None:
        """One environment step from `self.obs`: store the raw transition, update the normalisers,
        start a new episode where this one ended."""
        obs = self.obs
        action = self.act(obs)
        next_obs, r, term, trunc = self.env.step_numpy(action.astype(float))
        self.obs_norm.update(obs)
        self.rew_scale.observe(r, term or trunc)
        self.buffer.add(TensorDict({
            "observation": torch.from_numpy(obs), "action": torch.as_tensor(action),
            "next": {"observation": torch.from_numpy(next_obs), "reward": torch.tensor([r], dtype=torch.float32),
                     "terminated": torch.tensor([term])},
        }, batch_size=[]))
        self.step += 1
        self.obs = next_obs
        if term or trunc:
            self.episodes += 1
            self.obs = self.env.reset()["observation"].numpy()
