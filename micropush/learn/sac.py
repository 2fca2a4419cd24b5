"""SAC training of the residual policy (TorchRL's SACLoss), with evaluation, logs and resume.

The losses are TorchRL's `SACLoss`; by default (`loss="fused"`) they are evaluated by
`FusedSACLoss`, which computes the same numbers from the same parameters on plain tensors
(see fused_loss.py), because SACLoss's TensorDict machinery was most of the update's time.

The loop, top to bottom (cleanrl / TorchRL sota-implementations style):

    for each env step:
        act (uniform before `learning_starts`, then the stochastic actor on normalised obs)
        step the environment; store the raw transition; update the normalisers
        after `learning_starts`, every `update_every` steps: `updates_per_step` gradient steps
        every `validation.every` steps: the policy paired against the MPC alone
            (micropush.learn.validation), a row in eval.csv, the policy kept in snapshots/
        every `checkpoint_every` steps: a checkpoint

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

from micropush.control.policy_file import ResidualPolicy, save_policy
from micropush.learn import checkpoint, provenance
from micropush.learn.env import ResidualPushEnv
from micropush.learn.fused_loss import FusedSACLoss
from micropush.learn.networks import make_actor, make_qvalue, policy_from_actor
from micropush.learn.normalize import ObservationNorm, RewardScale
from micropush.learn.validation import Validation
from micropush.results import write_atomic
from micropush.schema import TrainSchema
from micropush.sweep_report import in_multirun

REFERENCE = "validation_reference.csv"  # the MPC alone on the validation's episodes


class SACTrainer:
    """Builds the networks, loss, optimisers and buffer; `train()` runs (or resumes) the loop.

    Args:
        env: training environment (randomised resets).
        cfg: the hyperparameters (`train.*`, e.g. `micropush.config.train_config()`); out_dir: where
            eval.csv, validation.csv, snapshots/, checkpoint/ and policy.pt go.
        meta: config and provenance recorded in the policy's sidecar.
        validation: the paired validation (None: no validation rows or snapshots).
        on_row: called with each new row of eval.csv (the training job mirrors it to its logger).
    """

    def __init__(self, env: ResidualPushEnv, cfg: TrainSchema, out_dir: Path, meta: dict | None = None,
                 validation: Validation | None = None, on_row=None):
        self.env, self.cfg, self.validation, self.on_row = env, cfg, validation, on_row
        self.out = Path(out_dir)
        self.out.mkdir(parents=True, exist_ok=True)
        self.meta = meta or {}
        torch.set_num_threads(cfg.threads)
        seeds = np.random.SeedSequence(cfg.seed).spawn(3)
        self.rng = np.random.default_rng(seeds[0])  # warm-up actions
        env.seed_episodes(int(seeds[1].generate_state(1)[0]))
        torch.manual_seed(int(seeds[2].generate_state(1)[0]))  # network init and policy sampling
        self.sample_gen = torch.Generator().manual_seed(int(seeds[2].generate_state(2)[1]))

        dim = env.obs_dim
        self.actor = make_actor(dim, 2, cfg.hidden)
        self.qvalue = make_qvalue(dim, 2, cfg.hidden)
        self.loss = SACLoss(self.actor, self.qvalue, num_qvalue_nets=2, loss_function="l2",
                            action_spec=env.action_spec, alpha_init=1.0, target_entropy="auto")
        self.loss.make_value_estimator(gamma=cfg.gamma)
        if cfg.loss not in ("fused", "torchrl"):
            raise ValueError(f"train.loss={cfg.loss!r}: allowed are 'fused' (default, the same losses on plain tensors) or 'torchrl'")
        # SACLoss owns every parameter either way; the fused path only computes its losses faster
        if cfg.precision != "fp32" and cfg.loss != "fused":
            raise ValueError(f"train.precision={cfg.precision!r} is not allowed with train.loss={cfg.loss!r}: only the fused loss has it")
        self.fused = FusedSACLoss(self.loss, cfg.gamma, cfg.precision) if cfg.loss == "fused" else None
        self.target = SoftUpdate(self.loss, tau=cfg.tau)
        # fused (single-kernel) Adam: the same update rule, a third of the foreach version's time here
        self.opt_actor = torch.optim.Adam(self.loss.actor_network_params.flatten_keys().values(), lr=cfg.lr, fused=True)
        self.opt_critic = torch.optim.Adam(self.loss.qvalue_network_params.flatten_keys().values(), lr=cfg.lr, fused=True)
        self.opt_alpha = torch.optim.Adam([self.loss.log_alpha], lr=cfg.lr, fused=True)
        self.buffer = ReplayBuffer(storage=LazyTensorStorage(cfg.buffer_size), batch_size=cfg.batch_size,
                                   generator=self.sample_gen)
        self.obs_norm = ObservationNorm(dim)
        self.rew_scale = RewardScale(cfg.gamma)
        self.step = 0
        self.episodes = 0
        self.updates = 0
        self.wall_s = 0.0  # training wall time up to the last checkpoint, over all resumed segments (s) ...
        self.wall_from_step = 0  # ... counted from this step (later than 0 for runs begun before the record)
        # one entry per start or resume: from which step, with which code and loss implementation
        self.segments: list[dict] = []
        self.log: list[dict] = []  # eval.csv: one summary row per validation
        self.val_rows: list[dict] = []  # validation.csv: its episodes
        try:  # TensorBoard when installed; eval.csv always
            from torch.utils.tensorboard import SummaryWriter

            self.tb = SummaryWriter(str(self.out / "tensorboard"))
        except ImportError:
            self.tb = None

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
            if self.tb is not None:
                row = self.log[-1]
                for k, v in row.items():
                    if k != "step" and isinstance(v, (int, float)):
                        self.tb.add_scalar(k, v, row["step"])
                self.tb.flush()

    def policy(self) -> ResidualPolicy:
        return policy_from_actor(self.actor, self.obs_norm.mean, self.obs_norm.var, self.cfg.hidden)

    def export(self, path: Path, final_eval: dict) -> None:
        counters = {"steps": self.step, "updates": self.updates, "episodes": self.episodes, "seed": self.cfg.seed,
                    "wall_s": self.wall_s, "wall_from_step": self.wall_from_step}
        # building the exported MLP draws torch's RNG: forked, so that exporting changes nothing
        with torch.random.fork_rng(devices=[]):
            save_policy(self.policy(), path, provenance.policy_sidecar(self.meta, self.segments, counters, final_eval))

    def validate(self, start_step: int, start_wall: float) -> dict:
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
               "steps_per_s": (self.step - start_step) / (time.perf_counter() - start_wall)}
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
        return {k: float(v.detach()) for k, v in losses.items() if k.startswith("loss")} | {"alpha": float(losses["alpha"].detach())}

    def act(self, obs: np.ndarray) -> np.ndarray:
        if self.step < self.cfg.learning_starts:
            return self.rng.uniform(-1.0, 1.0, size=2).astype(np.float32)
        # the actor's default is its deterministic mode: collection must sample from the policy
        with torch.no_grad(), set_exploration_type(ExplorationType.RANDOM):
            td = TensorDict({"observation": torch.as_tensor(self.obs_norm(obs), dtype=torch.float32)}, [])
            return self.actor(td)["action"].numpy()

    def train(self, evaluate: bool = True) -> dict:
        """Run (or resume) to `total_steps`; `evaluate=False` skips evaluation, checkpoints and the
        export (for the throughput benchmark)."""
        cfg = self.cfg
        resumed = cfg.resume and self.restore()
        start_wall = last_save = time.perf_counter()
        start_step = self.step
        if self.step < cfg.total_steps:  # a finished run rerun only exports: no new segment
            self.segments.append(provenance.segment(self.step, self.meta, cfg.loss, cfg.precision))
        obs = self.env.reset()["observation"].numpy()
        # None: no bar where stderr is not a terminal (logs); none in a multirun, whose sweep reports
        bar = tqdm(total=cfg.total_steps, initial=self.step, desc="SAC", unit="step",
                   disable=None if cfg.progress and not in_multirun() else True)
        if resumed:
            bar.write(f"resumed from step {self.step} ({len(self.log)} evaluation rows)")
        self.last_losses: dict = {}
        while self.step < cfg.total_steps:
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
            obs = next_obs
            if term or trunc:
                self.episodes += 1
                obs = self.env.reset()["observation"].numpy()
            if self.step >= cfg.learning_starts and self.step % cfg.update_every == 0:
                for _ in range(cfg.updates_per_step):
                    self.last_losses = self.update()
            bar.update(1)
            if not evaluate:
                continue
            if self.validation is not None and (self.step % cfg.validation.every == 0 or self.step == cfg.total_steps):
                row = self.validate(start_step, start_wall)
                bar.set_postfix(success_diff=f"{row['val_success_diff']:+.2f}", cte_diff=f"{row['val_cte_diff']:+.2f}")
            if self.step % cfg.checkpoint_every == 0 or self.step == cfg.total_steps:
                # cut the episode here (a time-limit truncation), so that a resumed run, which starts
                # with a fresh episode, replays this run exactly; the reset comes after the save.
                # The cut ends the episode for the return scaler too.
                self.episodes += 1
                self.rew_scale.end_episode()
                now = time.perf_counter()
                self.wall_s += now - last_save
                last_save = now
                self.save_checkpoint()
                if self.step < cfg.total_steps:
                    # the policy of the last checkpoint, for evaluation while the training goes on
                    # (its sidecar's steps < total_steps); the end of the run replaces it
                    self.export(self.out / "policy.pt", self.log[-1] if self.log else {})
                    obs = self.env.reset()["observation"].numpy()
        bar.close()
        final = self.log[-1] if self.log else {}
        if evaluate:
            self.export(self.out / "policy.pt", final)
        return final
