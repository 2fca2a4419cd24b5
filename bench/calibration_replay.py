"""The calibration's replay: plant-frames predicted per second, beside the simulator stepping the
same frames one episode at a time (its baseline), in one run.

A fit evaluates a population of candidate plants on every rollout window of the recordings
(micropush.calibration.rollouts.Replay); one "plant-frame" is one candidate advanced one frame in one
window. Measured on synthetic recordings (an excitation-like command sequence, the paper's flow
recorded), with the calibration's defaults: windows of 30 frames, 4 Brownian samples, a population
of 10; and without the samples (0), the motion the first fits used.
"""

from __future__ import annotations

import math
import os
import time

import numpy as np

from micropush.calibration.rollouts import Fixed, Replay, Track, windows
from micropush.config import make, option_values
from micropush.sim.flow import RecordedFlow

SHORT = os.environ.get("MICROPUSH_BENCH_SHORT") == "1"  # a few frames: the tests run every benchmark so
N, HORIZON, POP = (360 if SHORT else 3600), 30, 10  # one minute at 60 fps


def recording(seed: int = 0) -> tuple[Track, float]:
    """A one-minute recording of the simulator under switching commands; the simulator's rate (frames/s)."""
    rng = np.random.default_rng(seed)
    speeds = 8 * np.sin(np.arange(N + 1) / 70.0)
    channel = {k: v for k, v in option_values("flow", "none").items() if k != "_target_"}  # the shipped channel
    sim = make("simulator", flow=RecordedFlow(speeds, **channel))
    sim.reset(np.array([-20.0, 0.0]), np.array([0.0, 0.0]), rng)
    commands = [rng.normal(0, 30, 2) if (k // 6) % 3 else 30 * (sim.cell - sim.robot) / 17 for k in range(N)]
    robot, cell, freq, heading = [sim.robot], [sim.cell], [], []
    t0 = time.perf_counter()
    for u in commands:
        sim.step(u)
        robot.append(sim.robot)
        cell.append(sim.cell)
        freq.append(math.hypot(*sim.u_sent) / sim.k_f)
        heading.append(math.atan2(sim.u_sent[1], sim.u_sent[0]))
    rate = N / (time.perf_counter() - t0)
    ok = np.ones(N + 1, bool)
    return Track(np.array(robot), np.array(cell), ok, ok, np.append(freq, 0), np.append(heading, 0), speeds, sim.dt), rate


def main() -> None:
    track, sim_rate = recording()
    wins = windows([track], HORIZON, HORIZON)
    fixed = Fixed(3.85, 4, 200.0, 7.0, 10.0, 3.0, 1.0, 0.1, (200.0, 0.0, 0.0))
    params = {"gain_factor": 1.0, "tau_act": 0.05, "mobility_ratio": 0.25, "flow_coupling_robot": 0.5,
              "flow_coupling_cell": 1.0, "mu_static": 0.2, "mu_kinetic": 0.1, "flow_scale": 1.0}
    pop = {k: np.full(POP, v) for k, v in params.items()}
    print(f"calibration replay: {len(wins)} windows x {HORIZON} frames of a one-minute recording, a population of {POP}")
    print(f"  baseline: the simulator, one episode step by step   {sim_rate:12,.0f} frames/s")
    for samples in (0, 4):
        replay = Replay([track], wins, fixed, samples, (0.35, 0.5))
        times = []
        for _ in range(5):
            t0 = time.perf_counter()
            replay.errors(pop, 0)
            times.append(time.perf_counter() - t0)
        t = float(np.median(times))
        rate = POP * len(wins) * HORIZON / t
        print(f"  replay, {samples} Brownian samples: one generation {t * 1000:7.1f} ms  {rate:12,.0f} plant-frames/s "
              f"({rate / sim_rate:5.1f}x the simulator; {rate / max(samples, 1):,.0f} per rollout sample)")


if __name__ == "__main__":
    main()
