"""Simulator throughput: control steps per second of one environment, no controller.

Prints steps/s for still fluid and the paper's flow, beside the baseline it is judged against:
the 20,000 steps/s target of the simulator issue and real time (60 steps/s); then what the delay
predictor (micropush.sensing.predictor) adds per step at 3 + 2 frames of latency, beside the same
steps without it (its target: at most 0.05 ms).
"""

from __future__ import annotations

import os
import time

import numpy as np

from micropush.config import make

TARGET = 20_000.0  # steps/s
PREDICTOR_TARGET_MS = 0.05  # what the delay predictor may add to a step
SHORT = os.environ.get("MICROPUSH_BENCH_SHORT") == "1"  # a few steps: the tests run every benchmark so


def steps_per_second(flow, n: int = 30_000, repeats: int = 5, predictor=None, latency: int = 0) -> float:
    """Median over `repeats` of a plain step loop pushing the cell in contact (px/s command);
    `predictor` (with `latency` actuator steps): the delay predictor on every step."""
    rates = []
    rng = np.random.default_rng(0)
    commands = rng.uniform(-50, 50, size=(n, 2))
    commands[:, 0] = np.abs(commands[:, 0]) + 20  # mostly pushing: the contact branch runs
    for _ in range(repeats):
        sim = make("simulator", flow=flow, predictor=predictor, latency_steps=latency)
        sim.reset(np.array((-19.0, 0.0)), np.array((0.0, 0.0)), np.random.default_rng(1))
        t0 = time.perf_counter()
        for u in commands:
            sim.step(u)
        rates.append(n / (time.perf_counter() - t0))
    return float(np.median(rates))


def main() -> None:
    print("simulator step loop (one env, 4 substeps, sensing; median of 5 x 30k steps)")
    for name, flow in (("flow=none", make("flow", "none")), ("flow=poiseuille", make("flow", "poiseuille"))):
        rate = steps_per_second(flow, 300, 1) if SHORT else steps_per_second(flow)
        verdict = "meets" if rate >= TARGET else "BELOW"
        print(f"  {name:16s} {rate:10,.0f} steps/s  ({1e6 / rate:6.1f} us/step; {verdict} the target "
              f"{TARGET:,.0f} steps/s; {rate / 60:,.0f}x real time)")
    from micropush.sensing.predictor import DelayPredictor

    flow = make("flow", "poiseuille")
    n, repeats = (300, 1) if SHORT else (30_000, 5)
    without = steps_per_second(flow, n, repeats, latency=5)
    predictor = DelayPredictor(17.0, 0.1, (0.2, 0.8), 0.05, 4)
    with_it = steps_per_second(flow, n, repeats, predictor, latency=5)
    added = 1e3 / with_it - 1e3 / without
    print(f"  delay predictor over 5 frames: {1e3 / with_it:.4f} ms/step with it, {1e3 / without:.4f} ms/step without "
          f"(the baseline, same steps): adds {added:.4f} ms ({'meets' if added <= PREDICTOR_TARGET_MS else 'ABOVE'} "
          f"the target {PREDICTOR_TARGET_MS} ms)")


if __name__ == "__main__":
    main()
