"""Training throughput: our SAC loop against Stable-Baselines3 SAC on the same environment.

Both run the paper's update ratio (one environment step, then 2 gradient steps of batch 256 on
[256, 256] actor and twin critics, buffer 1e5) on the clover training environment with the MPC
inside, single-threaded, after a warm-up that fills the buffer. Prints env steps/s for each of
ours (the default float32 fused loss, its opt-in bfloat16 variant, TorchRL's SACLoss) and SB3's,
the ratios, and where our loop's time goes.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path
from tempfile import TemporaryDirectory

import numpy as np
import torch

from micropush.control.mpc import MPCController
from micropush.learn.env import ResidualPushEnv
from micropush.learn.sac import SACConfig, SACTrainer
from micropush.sim.flow import PoiseuilleFlow
from micropush.sim.simulator import Simulator
from micropush.task import curves
from micropush.task.pushing import PushingTask

WARMUP = 1000


def make_env(seed: int = 0) -> ResidualPushEnv:
    task = PushingTask(Simulator(flow=PoiseuilleFlow()), curves.clover(), randomize=True)
    return ResidualPushEnv(task, MPCController(), alpha=0.15, seed=seed)


def ours(steps: int, loss: str, precision: str = "fp32") -> tuple[float, dict]:
    cfg = SACConfig(total_steps=WARMUP, learning_starts=WARMUP, progress=False, loss=loss, precision=precision)
    with TemporaryDirectory() as d:
        trainer = SACTrainer(make_env(), make_env(1), cfg, Path(d))
        trainer.train(evaluate=False)  # the warm-up: uniform actions fill the buffer, no updates
        env = trainer.env
        parts = {"env step (MPC + sim)": 0.0, "2 SAC updates": 0.0}
        n = 100
        for _ in range(n):
            t0 = time.perf_counter()
            env.step_numpy(np.zeros(2))
            t1 = time.perf_counter()
            trainer.update()
            trainer.update()
            parts["env step (MPC + sim)"] += t1 - t0
            parts["2 SAC updates"] += time.perf_counter() - t1
        parts = {k: 1e3 * v / n for k, v in parts.items()}
        trainer.cfg.total_steps = trainer.step + steps
        t0 = time.perf_counter()
        trainer.train(evaluate=False)  # the real loop: act, step, store, normalise, 2 updates
        rate = steps / (time.perf_counter() - t0)
    parts["loop total"] = 1e3 / rate
    return rate, parts


def sb3(steps: int) -> float:
    from stable_baselines3 import SAC

    from micropush.learn.gym_env import GymResidualPushEnv

    env = GymResidualPushEnv(make_env())
    model = SAC("MlpPolicy", env, learning_rate=3e-4, buffer_size=100_000, learning_starts=WARMUP, batch_size=256,
                tau=0.005, gamma=0.99, train_freq=1, gradient_steps=2, policy_kwargs={"net_arch": [256, 256]},
                seed=0, device="cpu", verbose=0)
    model.learn(total_timesteps=WARMUP)
    t0 = time.perf_counter()
    model.learn(total_timesteps=steps, reset_num_timesteps=False)
    return steps / (time.perf_counter() - t0)


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__)
    p.add_argument("--steps", type=int, default=1000, help="timed environment steps after the warm-up")
    args = p.parse_args()
    torch.set_num_threads(1)
    variants = {"train.loss=fused (default)": ("fused", "fp32"), "train.loss=fused train.precision=bf16": ("fused", "bf16"),
                "train.loss=torchrl": ("torchrl", "fp32")}
    rates = {}
    for name, (loss, precision) in variants.items():
        rates[name], parts = ours(args.steps, loss, precision)
        print(f"  where one step of ours ({name}) goes (ms): " + ", ".join(f"{k} {v:.2f}" for k, v in parts.items()),
              flush=True)
    ref = sb3(args.steps)
    print(f"SAC training throughput, {args.steps} env steps after {WARMUP} warm-up steps, 1 thread")
    for name, rate in rates.items():
        print(f"  micropush SAC, {name:40s} {rate:6.1f} env steps/s   {rate / ref:.2f}x SB3 (target 1.5x)")
    print(f"  Stable-Baselines3 SAC (baseline){'':23s} {ref:6.1f} env steps/s")


if __name__ == "__main__":
    main()
