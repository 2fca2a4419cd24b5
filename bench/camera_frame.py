"""The camera's per-frame cost beside state sensing, on one core.

Per frame of sensing=camera at a 640x480 field of view: render the crops the tracker reads, locate
both objects, update their filters (the robot pushing the cell in contact, so the circle fits run);
then one simulator step with each sensing, and a whole MPC episode with each. Prints the medians
and p99 beside the goal (median <= 2 ms, p99 <= 5 ms a frame; a camera episode <= ~5x a state one).
"""

from __future__ import annotations

import os
import time

import numpy as np

os.environ.setdefault("OMP_NUM_THREADS", "1")

GOAL_MEDIAN_MS, GOAL_P99_MS, GOAL_EPISODE_RATIO = 2.0, 5.0, 5.0
SHORT = os.environ.get("MICROPUSH_BENCH_SHORT") == "1"  # a few frames: the tests run every benchmark so


def frame_costs(locator: str, n: int = 1500, gap: float = 0.05) -> np.ndarray:
    from micropush.config import make

    class Plant:
        dt, robot_radius, cell_radius = 1.0 / 60.0, 7.0, 10.0

    cam = make("sensing", "camera", locator=locator)  # the shipped camera and its tracker
    cam.reset(np.random.default_rng(0), Plant)
    rx, ry = -100.0, 0.0
    cam.measure(rx, ry, rx + 17.0 + gap, ry, first=True)
    out = np.empty(n)
    for k in range(n):
        heading = 0.3 * np.sin(k / 50.0)
        rx, ry = rx + 40 / 60 * np.cos(heading), ry + 40 / 60 * np.sin(heading)
        if rx > 150:  # a new episode near the left wall
            rx = -100.0
            cam.reset(np.random.default_rng(k), Plant)
            cam.measure(rx, ry, rx + 17.0 + gap, ry, first=True)
        t0 = time.perf_counter()
        cam.measure(rx, ry, rx + (17.0 + gap) * np.cos(heading), ry + (17.0 + gap) * np.sin(heading))
        out[k] = time.perf_counter() - t0
    return out * 1e3


def episode_seconds(sensing: str, seeds=(0, 1)) -> tuple[float, int]:
    from micropush.build import build_controller, build_task
    from micropush.config import compose_config
    from micropush.rollout import run_episode

    cfg = compose_config(["controller=mpc", "curve=clover", f"sensing={sensing}", *(["task.max_steps=20"] if SHORT else [])])
    task, controller = build_task(cfg), build_controller(cfg)
    steps, t0 = 0, time.process_time()
    for s in seeds:
        row, _ = run_episode(task, controller, s, trace=False)
        steps += row["steps"]
    return time.process_time() - t0, steps


def main() -> None:
    import torch

    torch.set_num_threads(1)
    print("camera sensing, per frame (640x480: render the crops, locate both, filter; wall time on one core)")
    # in contact both locators fit circles through the outlines; apart, each uses its own locate
    for locator, gap, n in (("opencv", 0.05, 1500), ("opencv", 30.0, 1500), ("trackpy", 30.0, 300)):
        c = frame_costs(locator, 20 if SHORT else n, gap)
        med, p99 = np.median(c), np.percentile(c, 99)
        verdict = "meets" if med <= GOAL_MEDIAN_MS and p99 <= GOAL_P99_MS else "MISSES"
        where = "in contact" if gap < 1 else "apart"
        print(f"  locator={locator:8s} {where:10s} median {med:6.3f} ms  p99 {p99:6.3f} ms  max {c.max():6.2f} ms  "
              f"({n} frames; {verdict} the goal: median <= {GOAL_MEDIAN_MS:g}, p99 <= {GOAL_P99_MS:g} ms)")
    print("an MPC episode on clover under the paper's flow (CPU s per step, 2 seeds), state against camera")
    st, sn = episode_seconds("state")
    ct, cn = episode_seconds("camera")
    ratio = (ct / cn) / (st / sn)
    verdict = "meets" if ratio <= GOAL_EPISODE_RATIO else "MISSES"
    print(f"  sensing=state   {1e3 * st / sn:7.3f} ms/step ({sn} steps)   (baseline)")
    print(f"  sensing=camera  {1e3 * ct / cn:7.3f} ms/step ({cn} steps)   {ratio:.2f}x state ({verdict} the goal "
          f"<= {GOAL_EPISODE_RATIO:g}x)")


if __name__ == "__main__":
    main()
