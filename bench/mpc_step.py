"""MPC step time: the controller's fast path against a plain cvxpy solve of the same problem.

Records the observations of one MPC episode (clover, the paper's flow), then times, on the same
observations, (a) one `MPCController.act` step (phase, parameters, direct Clarabel solve, u) and
(b) the same step with `fast_path=False`, i.e. `problem.solve(solver=CLARABEL)` through cvxpy's
DPP cache. Prints median and p95 of each, and their ratio.
"""

from __future__ import annotations

import time

import numpy as np

from micropush.control.mpc import MPCController
from micropush.seeding import episode_rngs
from micropush.sim.flow import PoiseuilleFlow
from micropush.sim.simulator import Simulator
from micropush.task import curves
from micropush.task.pushing import PushingTask

TARGET_MS = 0.5


def record(steps: int = 1200) -> list:
    task = PushingTask(Simulator(flow=PoiseuilleFlow()), curves.clover())
    ctl = MPCController()
    task_rng, ctl_rng = episode_rngs(0)
    obs = task.reset(task_rng)
    ctl.reset(ctl_rng)
    seen = []
    for _ in range(steps):
        seen.append(obs)
        if task.step(ctl.act(obs)).outcome:
            break
        obs = task.observe()
    return seen


def time_steps(ctl: MPCController, observations: list) -> np.ndarray:
    ctl.reset(np.random.default_rng(0))
    out = np.empty(len(observations))
    for i, obs in enumerate(observations):
        t0 = time.perf_counter()
        ctl.act(obs)
        out[i] = time.perf_counter() - t0
    return out * 1e3


def main() -> None:
    observations = record()
    fast = time_steps(MPCController(), observations)
    plain = time_steps(MPCController(fast_path=False), observations)
    print(f"MPC step on {len(observations)} recorded observations (clover, paper's flow, H={MPCController().H})")
    for name, t in (("controller fast path", fast), ("plain cvxpy solve", plain)):
        print(f"  {name:22s} median {np.median(t):6.3f} ms   p95 {np.percentile(t, 95):6.3f} ms")
    verdict = "meets" if np.median(fast) <= TARGET_MS else "MISSES"
    print(f"  speed-up {np.median(plain) / np.median(fast):.1f}x (median); fast path {verdict} the "
          f"{TARGET_MS} ms target")


if __name__ == "__main__":
    main()
