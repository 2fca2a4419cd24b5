"""Simulator throughput: control steps per second of one environment, no controller.

Prints steps/s for still fluid and the paper's flow, beside the baseline it is judged against:
the 20,000 steps/s target of the simulator issue and real time (60 steps/s).
"""

from __future__ import annotations

import os
import time

import numpy as np

from micropush.config import make

TARGET = 20_000.0  # steps/s
SHORT = os.environ.get("MICROPUSH_BENCH_SHORT") == "1"  # a few steps: the tests run every benchmark so


def steps_per_second(flow, n: int = 30_000, repeats: int = 5) -> float:
    """Median over `repeats` of a plain step loop pushing the cell in contact (px/s command)."""
    rates = []
    rng = np.random.default_rng(0)
    commands = rng.uniform(-50, 50, size=(n, 2))
    commands[:, 0] = np.abs(commands[:, 0]) + 20  # mostly pushing: the contact branch runs
    for _ in range(repeats):
        sim = make("simulator", flow=flow)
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


if __name__ == "__main__":
    main()
