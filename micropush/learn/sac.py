"""SAC training of the residual policy (TorchRL's SACLoss), with evaluation, logs and resume.

The losses are TorchRL's `SACLoss`; by default (`loss="fused"`) they are evaluated by
`FusedSACLoss`, which computes the same numbers from the same parameters on plain tensors
(see fused_loss.py), because SACLoss's TensorDict machinery was most of the update's time.

The loop, top to bottom (cleanrl / TorchRL sota-implementations style):

    for each env step:
        act (uniform before `learning_starts`, then the stochastic actor on normalised obs)
        step the environment; store the raw transition; update the normalisers
        after `learning_starts`: `updates_per_step` gradient steps on replay batches
        every `eval_every` steps: deterministic evaluation, a row in eval.csv, a checkpoint

Observations are stored raw and normalised with the running statistics when sampled; rewards are
scaled by the running std of the discounted return (training only). At a checkpoint the
running episode is cut as a time-limit truncation and a fresh one starts, so that a resumed run
replays exactly what an uninterrupted run would have done.
"""

from __future__ import annotations

import math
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
from micropush.control.resrl import ResidualMPCController
from micropush.evaluate import run_episode
from micropush.learn import checkpoint, provenance
from micropush.learn.env import ResidualPushEnv
from micropush.learn.fused_loss import FusedSACLoss
from micropush.learn.networks import make_actor, make_qvalue, policy_from_actor
from micropush.learn.normalize import ObservationNorm, RewardScale
from micropush.learn.reward import ReturnMeter
from micropush.results import write_atomic
from micropush.schema import TrainSchema


def evaluate_policy(env: ResidualPushEnv, policy: ResidualPolicy | None, seeds: list[int]) -> dict:
    """Deterministic episodes of ResRL-MPC with the frozen `policy` on the evaluation task, through
    `run_episode` and `EpisodeMetrics` like every other evaluation; mean return, success,
    progress, CTE (px, over all steps) and completion time (s, over successes). `policy=None`:
    the nominal MPC alone (alpha = 0, which reproduces it exactly), the level a training's
    evaluation rows are read against."""
    controller = (ResidualMPCController(env.mpc, 0.0) if policy is None else
                  ResidualMPCController(env.mpc, env.alpha, policy, gate=env.gate, observe_flow=env.observe_flow))
    meter = ReturnMeter(env.weights, env.v_max)
    rows = [run_episode(env.task, controller, s, trace=False, meters=[meter])[0] for s in seeds]
    times = [r["completion_time_s"] for r in rows]
    return {
        "eval_return": float(np.mean([r["return"] for r in rows])),
        "eval_success": float(np.mean([r["success"] for r in rows])),
        "eval_progress": float(np.mean([r["progress"] for r in rows])),
        "eval_cte": float(np.mean([r["cte_mean"] for r in rows])),
        "eval_time_succ": float(np.nanmean(times)) if any(r["success"] for r in rows) else math.nan,
    }


class SACTrainer:
    """Builds the networks, loss, optimisers and buffer; `train()` runs (or resumes) the loop.

    Args:
        env: training environment (randomised resets); eval_env: deterministic evaluation one.
        cfg: the hyperparameters (`train.*`, e.g. `micropush.config.train_config()`); out_dir: where eval.csv, checkpoint/ and policy.pt go.
        meta: config and provenance recorded in the policy's sidecar.
    """

    def __init__(self, env: ResidualPushEnv, eval_env: ResidualPushEnv, cfg: TrainSchema, out_dir: Path, meta: dict | None = None):
        self.env, self.eval_env, self.cfg = env, eval_env, cfg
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
        self.log: list[dict] = []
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
        save_policy(self.policy(), path, provenance.policy_sidecar(self.meta, self.segments, counters, final_eval))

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
        bar = tqdm(total=cfg.total_steps, initial=self.step, desc="SAC", unit="step",
                   disable=None if cfg.progress else True)  # None: no bar where stderr is not a terminal (logs)
        if resumed:
            bar.write(f"resumed from step {self.step} ({len(self.log)} evaluation rows)")
        last_losses: dict = {}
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
            if self.step >= cfg.learning_starts:
                for _ in range(cfg.updates_per_step):
                    last_losses = self.update()
            bar.update(1)
            if not evaluate:
                continue
            if self.step % cfg.eval_every == 0 or self.step == cfg.total_steps:
                row = {"step": self.step, "episodes": self.episodes, "updates": self.updates,
                       **evaluate_policy(self.eval_env, self.policy(), list(range(cfg.eval_seed, cfg.eval_seed + cfg.eval_episodes))),
                       **last_losses,
                       "steps_per_s": (self.step - start_step) / (time.perf_counter() - start_wall)}
                self.log.append(row)
                self.write_log()
                bar.set_postfix(eval_success=f"{row['eval_success']:.2f}", eval_return=f"{row['eval_return']:.1f}")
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
                    # (its sidecar's steps < total_steps); the end of the run replaces it. Building
                    # the exported MLP draws torch's RNG: forked, so a resumed run still replays
                    with torch.random.fork_rng(devices=[]):
                        self.export(self.out / "policy.pt", self.log[-1] if self.log else {})
                    obs = self.env.reset()["observation"].numpy()
        bar.close()
        final = self.log[-1] if self.log else {}
        if evaluate:
            self.export(self.out / "policy.pt", final)
        return final
