"""Training throughput: our SAC loop against Stable-Baselines3 SAC on the same environment.

Both run the paper's update ratio (one environment step, then 2 gradient steps of batch 256 on
[256, 256] actor and twin critics, buffer 1e5) on the clover training environment with the MPC
inside, single-threaded, after a warm-up that fills the buffer. Prints env steps/s for each of
ours (the default float32 fused loss, its opt-in bfloat16 variant, TorchRL's SACLoss) and SB3's,
the ratios, and where our loop's time goes; then the cheaper protocols (train=fast: 1 update every
4 environment steps; train=lean: fast stopped at 2e5 steps) beside the paper's (train=sac), all
measured in the same run (wall and CPU time, and the ratio of a whole training's CPU time), and
the cheaper protocol with LayerNorm critics (train.critic_layernorm=true). `--protocols` prints
only the protocols' table.

It also times the bare-update floor: one SAC update written in plain PyTorch (cleanrl style: two
`nn.Linear` critics, their targets, the actor, fused Adam, Polyak targets) on random batches of the
same shapes. Twice that floor is what 2 updates per env step cost at least in float32, so it says
how far any loop on this machine could go.
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import time
from pathlib import Path
from tempfile import TemporaryDirectory

import numpy as np
import torch

from micropush.config import make, train_config
from micropush.learn.env import ResidualPushEnv
from micropush.learn.fused_loss import native_bf16, tanh_normal_log_prob
from micropush.learn.sac import SACTrainer

SHORT = os.environ.get("MICROPUSH_BENCH_SHORT") == "1"  # a few steps: the tests run every benchmark so
WARMUP = 300 if SHORT else 1000


def make_env(seed: int = 0) -> ResidualPushEnv:
    task = make("task", simulator=make("simulator", flow="poiseuille"), waypoints=make("curve", "clover"), randomize=True)
    return ResidualPushEnv(task, make("controller", "mpc"), alpha=0.15, weights=make("reward", "paper"), gate=True,
                           observe_flow=False, seed=seed)


def ours(steps: int, loss: str, precision: str = "fp32", preset: str = "sac", **values) -> tuple[float, dict]:
    """Env steps/s of our loop under the `train=<preset>` protocol (`values` replacing its fields),
    and (for the paper's) where a step goes."""
    cfg = train_config(preset, total_steps=WARMUP, learning_starts=WARMUP, progress=False, loss=loss, precision=precision,
                       **values)
    with TemporaryDirectory() as d:
        trainer = SACTrainer(make_env(), cfg, Path(d))
        trainer.train(evaluate=False)  # the warm-up: uniform actions fill the buffer, no updates
        env = trainer.env
        if preset != "sac":
            trainer.cfg = dataclasses.replace(trainer.cfg, total_steps=trainer.step + steps)
            t0, c0 = time.perf_counter(), time.process_time()
            trainer.train(evaluate=False)
            return steps / (time.perf_counter() - t0), {"cpu_rate": steps / (time.process_time() - c0)}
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
        trainer.cfg = dataclasses.replace(trainer.cfg, total_steps=trainer.step + steps)
        t0, c0 = time.perf_counter(), time.process_time()
        trainer.train(evaluate=False)  # the real loop: act, step, store, normalise, 2 updates
        rate = steps / (time.perf_counter() - t0)
        cpu_rate = steps / (time.process_time() - c0)
    parts["loop total"] = 1e3 / rate
    return rate, {**parts, "cpu_rate": cpu_rate}


def bare_update_ms(n: int = 300, hidden: int = 256, batch: int = 256, obs_dim: int = 16, act_dim: int = 2) -> float:
    """Mean time of one plain-PyTorch SAC update (ms), after 20 warm-up updates."""
    gen = torch.Generator().manual_seed(0)

    def mlp(i: int, o: int) -> torch.nn.Sequential:
        return torch.nn.Sequential(torch.nn.Linear(i, hidden), torch.nn.ReLU(), torch.nn.Linear(hidden, hidden),
                                   torch.nn.ReLU(), torch.nn.Linear(hidden, o))

    actor, q1, q2 = mlp(obs_dim, 2 * act_dim), mlp(obs_dim + act_dim, 1), mlp(obs_dim + act_dim, 1)
    t1, t2 = mlp(obs_dim + act_dim, 1), mlp(obs_dim + act_dim, 1)
    t1.load_state_dict(q1.state_dict())
    t2.load_state_dict(q2.state_dict())
    log_alpha = torch.zeros(1, requires_grad=True)
    q_params = list(q1.parameters()) + list(q2.parameters())
    t_params = list(t1.parameters()) + list(t2.parameters())
    opt_q = torch.optim.Adam(q_params, lr=3e-4, fused=True)
    opt_a = torch.optim.Adam(actor.parameters(), lr=3e-4, fused=True)
    opt_alpha = torch.optim.Adam([log_alpha], lr=3e-4, fused=True)
    obs, next_obs = torch.randn(batch, obs_dim, generator=gen), torch.randn(batch, obs_dim, generator=gen)
    action = torch.rand(batch, act_dim, generator=gen) * 2 - 1
    reward, done = torch.randn(batch, generator=gen), torch.zeros(batch)

    def policy(x):
        loc, log_scale = actor(x).chunk(2, -1)
        scale = torch.nn.functional.softplus(log_scale) + 1e-4
        u = loc + scale * torch.randn(loc.shape, generator=gen)
        return torch.tanh(u), tanh_normal_log_prob(u, loc, scale)

    def update() -> None:
        alpha = log_alpha.detach().exp()
        with torch.no_grad():
            a_next, lp_next = policy(next_obs)
            x = torch.cat([next_obs, a_next], -1)
            target = reward + 0.99 * (1 - done) * (torch.min(t1(x), t2(x)).squeeze(-1) - alpha * lp_next)
        x = torch.cat([obs, action], -1)
        loss_q = ((q1(x).squeeze(-1) - target) ** 2).mean() + ((q2(x).squeeze(-1) - target) ** 2).mean()
        opt_q.zero_grad()
        loss_q.backward()
        opt_q.step()
        a, lp = policy(obs)
        x = torch.cat([obs, a], -1)
        loss_a = (alpha * lp - torch.min(q1(x), q2(x)).squeeze(-1)).mean()
        opt_a.zero_grad()
        loss_a.backward()
        opt_a.step()
        loss_alpha = (-log_alpha * (lp.detach() - act_dim)).mean()
        opt_alpha.zero_grad()
        loss_alpha.backward()
        opt_alpha.step()
        with torch.no_grad():
            torch._foreach_lerp_(t_params, q_params, 0.005)

    for _ in range(20):
        update()
    t0 = time.perf_counter()
    for _ in range(n):
        update()
    return 1e3 * (time.perf_counter() - t0) / n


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


def protocols(steps: int) -> dict:
    """The paper's protocol (train=sac) beside the cheaper ones (train=fast, train=lean), same loop
    and loss, measured in this run: env steps/s of wall and of the process's CPU time, and what a
    whole training of each costs (its total_steps at that rate; validation not included)."""
    rows = {}
    for preset, timed in (("sac", steps), ("fast", 4 * steps), ("lean", 4 * steps)):
        wall, parts = ours(timed, "fused", "fp32", preset=preset)
        rows[preset] = (wall, parts["cpu_rate"], train_config(preset).total_steps)
    sac_cpu = rows["sac"][2] / rows["sac"][1]
    print("Training protocols, 1 thread (validation not included; CPU: the process's own time):")
    about = {"sac": "the paper's: 2 updates every step", "fast": "1 update every 4 steps",
             "lean": "train=fast stopped at 2e5 steps"}
    for preset, (wall, cpu, total) in rows.items():
        whole = total / cpu
        print(f"  train={preset:5s} ({about[preset]:34s}) {wall:6.1f} env steps/s wall, {cpu:6.1f} per CPU-second; "
              f"{total:7d} steps: a training {whole / 3600:.2f} h of CPU ({whole:6.0f} s), {whole / sac_cpu:.3f} of train=sac's",
              flush=True)
    return rows


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__)
    p.add_argument("--steps", type=int, default=10 if SHORT else 1000, help="timed environment steps after the warm-up")
    p.add_argument("--protocols", action="store_true", help="only the protocols' table (sac, fast, lean)")
    args = p.parse_args()
    torch.set_num_threads(1)
    if args.protocols:
        protocols(args.steps)
        return
    flag = native_bf16()
    print(f"native bfloat16 on this CPU: {flag or 'none (no avx512_bf16 / amx_bf16): train.precision=bf16 is refused, not timed'}")
    variants = {"train.loss=fused (default)": ("fused", "fp32"), "train.loss=torchrl": ("torchrl", "fp32")}
    if flag:
        variants["train.loss=fused train.precision=bf16"] = ("fused", "bf16")
    rates = {}
    for name, (loss, precision) in variants.items():
        rates[name], parts = ours(args.steps, loss, precision)
        print(f"  where one step of ours ({name}) goes (ms): " + ", ".join(f"{k} {v:.2f}" for k, v in parts.items()
                                                                          if k != "cpu_rate"), flush=True)
    protocols(args.steps)
    fast = ours(4 * args.steps, "fused", "fp32", preset="fast")[0]
    normed = ours(4 * args.steps, "fused", "fp32", preset="fast", critic_layernorm=True)[0]
    print(f"  train=fast train.critic_layernorm=true {normed:6.1f} env steps/s ({fast / normed:.2f} of train=fast's time)",
          flush=True)
    floor = bare_update_ms(5 if SHORT else 300)
    ref = sb3(args.steps)
    print(f"SAC training throughput, {args.steps} env steps after {WARMUP} warm-up steps, 1 thread")
    for name, rate in rates.items():
        print(f"  micropush SAC, {name:40s} {rate:6.1f} env steps/s   {rate / ref:.2f}x SB3 (target 1.5x)")
    print(f"  Stable-Baselines3 SAC (baseline){'':23s} {ref:6.1f} env steps/s")
    budget = 1e3 / (1.5 * ref)
    print(f"  bare-update floor (plain PyTorch, float32): {floor:.2f} ms per update; 1.5x SB3 allows {budget:.2f} ms "
          f"per env step, of which 2 bare updates take {2 * floor:.2f} ms ({2 * floor / budget:.0%})")


if __name__ == "__main__":
    main()
