"""MPC step time: the controller's fast path against a plain cvxpy solve of the same problem.

The fast path hands Clarabel the condensed problem (the commands only, `CondensedFastPath`);
cvxpy canonicalises the same problem with its auxiliary variables. Both are also compared with
the exact optimum (`kkt_solution`), which says how far each tolerance leaves the plan.

Records the observations of one MPC episode (clover, the paper's flow), then times, on the same
observations, (a) one `MPCController.act` step (phase, parameters, direct Clarabel solve, u),
(b) Clarabel's own solve inside it (so the part outside Clarabel is (a) minus (b)) and (c) the
same step with `fast_path=False`, i.e. `problem.solve(solver=CLARABEL)` through cvxpy's DPP
cache; then ResRL-MPC's extra cost per step over its MPC (observation, the frozen MLP's forward
in numpy, composition), against the torch forward of the same MLP. Prints medians and p95s and
the targets: outside Clarabel <= 1/4 of the step, the residual's extra <= 0.1 ms.
"""

from __future__ import annotations

import os
import time

import numpy as np

from micropush.config import make, option_values
from micropush.seeding import episode_rngs

TARGET_MS = 0.5
SHORT = os.environ.get("MICROPUSH_BENCH_SHORT") == "1"  # a few steps: the tests run every benchmark so


def record(steps: int = 1200) -> list:
    task = make("task", simulator=make("simulator", flow="poiseuille"), waypoints=make("curve", "clover"))
    ctl = make("controller", "mpc")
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


def time_steps(ctl, observations: list) -> tuple[np.ndarray, np.ndarray]:
    """Per-step wall time of ctl.act and of Clarabel's solve inside it (ms)."""
    ctl.reset(np.random.default_rng(0))
    fast = getattr(ctl, "fast", None) or getattr(getattr(ctl, "mpc", None), "fast", None)
    out, solve, update = (np.zeros(len(observations)) for _ in range(3))
    for i, obs in enumerate(observations):
        before = (fast.solve_seconds, fast.update_seconds) if fast is not None else (0.0, 0.0)
        t0 = time.perf_counter()
        ctl.act(obs)
        out[i] = time.perf_counter() - t0
        if fast is not None:
            solve[i], update[i] = fast.solve_seconds - before[0], fast.update_seconds - before[1]
    return out * 1e3, solve * 1e3, update * 1e3


def accuracy(observations: list) -> tuple[list, list]:
    """Max |u - u*| (px/s) of the fast path and of cvxpy's solve, u* the certified optimum."""
    ctl, tight = make("controller", "mpc"), make("controller", "mpc", solver_tol=1e-9)
    fast_err, cvxpy_err = [], []
    for obs in observations:
        _, values = ctl.parameters(obs)
        _, u_tight = tight.fast.solve(values)
        exact = None if u_tight is None else ctl.fast.kkt_solution(values, u_tight)
        _, u = ctl.fast.solve(values)
        ctl.problem.set(values)
        _, u_cvxpy = ctl.problem.solve(**ctl.solver_opts)
        if exact is not None and u is not None and u_cvxpy is not None:
            fast_err.append(np.abs(u - exact).max())
            cvxpy_err.append(np.abs(u_cvxpy - exact).max())
    return fast_err, cvxpy_err


def line(name: str, t: np.ndarray) -> str:
    return f"  {name:34s} median {np.median(t):6.3f} ms   p95 {np.percentile(t, 95):6.3f} ms"


def main() -> None:
    import torch

    from micropush.control.policy_file import resolve_policy
    from micropush.control.residual import observation

    observations = record(40 if SHORT else 1200)
    step, clarabel_solve, clarabel_update = time_steps(make("controller", "mpc"), observations)
    plain, _, _ = time_steps(make("controller", "mpc", fast_path=False), observations)
    python = step - clarabel_solve - clarabel_update
    horizon = make("controller", "mpc").H
    print(f"MPC step on {len(observations)} recorded observations (clover, paper's flow, H={horizon})")
    print(line("controller step, fast path", step))
    print(line("  Clarabel's solve", clarabel_solve))
    print(line("  Clarabel's data update (q, A, b)", clarabel_update))
    print(line("  ours (phase, parameters, data, u)", python))
    print(line("plain cvxpy re-solve (baseline)", plain))
    share = np.median(python) / np.median(step)
    both = np.median(python + clarabel_update) / np.median(step)
    fast_err, cvxpy_err = accuracy(observations[::10])
    print(f"  plan vs the exact (KKT-certified) optimum, max |du| over {len(fast_err)} states: fast path "
          f"{max(fast_err):.1e} px/s, cvxpy at the same tolerance {max(cvxpy_err):.1e} px/s")
    print(f"  speed-up {np.median(plain) / np.median(step):.1f}x over cvxpy (median); our Python {100 * share:.1f}% of "
          f"the step ({'meets' if share <= 0.25 else 'MISSES'} the 25% target), {100 * both:.1f}% with Clarabel's data "
          f"update counted outside; step {'meets' if np.median(step) <= TARGET_MS else 'misses'} the {TARGET_MS} ms target")

    res = make("controller", "resrl", mpc=make("controller", "mpc"), alpha=0.15, policy=resolve_policy("resrl_clover_a015_s0").as_posix())
    res_step, _, _ = time_steps(res, observations)
    mpc_step, _, _ = time_steps(make("controller", "mpc"), observations)
    extra = np.median(res_step) - np.median(mpc_step)
    sim = option_values("simulator")
    obs_vec = [observation(o, np.zeros(2), True, sim["v_max"], 2 * sim["half_extent"]) for o in observations]
    t_np, t_torch = [], []
    for x in obs_vec:
        t0 = time.perf_counter()
        res.forward(x)
        t1 = time.perf_counter()
        res.policy(torch.from_numpy(x)).numpy()
        t_torch.append(time.perf_counter() - t1)
        t_np.append(t1 - t0)
    print("ResRL-MPC (shipped policy) on the same observations")
    print(line("ResRL-MPC step", res_step))
    print(f"  extra over its MPC (median): {extra:.3f} ms ({'meets' if extra <= 0.1 else 'MISSES'} the 0.1 ms target)")
    print(line("MLP forward, numpy (used)", 1e3 * np.array(t_np)))
    print(line("MLP forward, torch (baseline)", 1e3 * np.array(t_torch)))


if __name__ == "__main__":
    main()
