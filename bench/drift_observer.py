"""The drift observer (micropush.sensing.observer): its accuracy against the true centreline speed
at each stress flow scale, and what it adds per step beside the same steps without it.

Accuracy: the PID on clover under the paper's flow scaled 1, 1.5, 2 and 2.5x, state sensing, three
seeds each (the first second of each episode left out: the estimate starts at zero); RMSE of the
estimated centreline speed (px/s) beside the true speed's own spread, and the lag (steps) that best
aligns the estimate with the truth. Cost: a step with the observer against one without (target:
at most 0.02 ms added).
"""

from __future__ import annotations

import os
import time

import numpy as np

from micropush.build import Builder
from micropush.config import compose_run, make
from micropush.rollout import Episode

SHORT = os.environ.get("MICROPUSH_BENCH_SHORT") == "1"
TARGET_MS = 0.02
SCALES = (1.0, 1.5, 2.0, 2.5)


def accuracy(scale: float, seeds: int, max_steps: int | None) -> tuple[float, float, int]:
    """(RMSE px/s, sd of the true speed px/s, lag in steps) of the observer on `seeds` episodes."""
    extra = [f"task.max_steps={max_steps}"] if max_steps else []
    cfg, _ = compose_run(["controller=pid", "flow=poiseuille", "curve=clover", "sensing.observe_drift=true",
                          f"flow.scale={scale}", *extra])
    task, controller = Builder(cfg)()
    est, true = [], []
    for seed in range(seeds):
        episode = Episode(task, controller, seed, False)
        e, t = [], []
        while not episode.done:
            episode.step()
            e.append(task.plant.observer.flow_speed)
            t.append(task.plant.flow.speed)
        est.append(np.array(e[60:]))
        true.append(np.array(t[60:]))
    err = np.concatenate([a - b for a, b in zip(est, true)])

    def shifted(lag):
        return float(np.mean(np.concatenate([(a[lag:] - b[:len(b) - lag]) ** 2 for a, b in zip(est, true)])))

    lag = min(range(0, min(120, min(len(a) for a in est) - 1), 3), key=shifted)
    return float(np.sqrt(np.mean(err ** 2))), float(np.std(np.concatenate(true))), lag


def step_ms(observer, n: int) -> float:
    """ms per simulator step pushing the cell, with `observer` (None: without)."""
    times = []
    commands = np.random.default_rng(0).uniform(-50, 50, size=(n, 2))
    commands[:, 0] = np.abs(commands[:, 0]) + 20
    for _ in range(1 if SHORT else 5):
        sim = make("simulator", flow="poiseuille", observer=observer)
        sim.reset(np.array((-19.0, 0.0)), np.array((0.0, 0.0)), np.random.default_rng(1))
        t0 = time.perf_counter()
        for u in commands:
            sim.step(u)
        times.append((time.perf_counter() - t0) / n * 1e3)
    return float(np.median(times))


def main() -> None:
    from micropush.build import build_observer

    print("drift observer: estimated centreline speed against the true one (PID, clover, state sensing, tau 0.5 s)")
    for scale in SCALES[:1] if SHORT else SCALES:
        rmse, sd, lag = accuracy(scale, 1 if SHORT else 3, 200 if SHORT else None)
        print(f"  flow x{scale:<4g} RMSE {rmse:5.2f} px/s (the true speed's sd {sd:5.2f} px/s), lag {lag} steps "
              f"({lag / 60:.2f} s)")
    cfg, _ = compose_run(["sensing.observe_drift=true"])
    n = 300 if SHORT else 30_000
    without, with_it = step_ms(None, n), step_ms(build_observer(cfg), n)
    added = with_it - without
    print(f"  cost: {with_it:.4f} ms/step with it, {without:.4f} ms/step without (the baseline, same steps): adds "
          f"{added:.4f} ms ({'meets' if added <= TARGET_MS else 'ABOVE'} the target {TARGET_MS} ms)")


if __name__ == "__main__":
    main()
