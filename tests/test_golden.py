"""Golden-trajectory regression: a PID episode under the paper's flow, step by step.

Any change to the physics, the flow process, sensing, the task or the PID law changes these
numbers. If the change is intended, regenerate the file and say why in the commit:
    MICROPUSH_REGEN_GOLDEN=1 python -m pytest tests/test_golden.py
"""

import os
from pathlib import Path

import pandas as pd
from conftest import make_controller, make_sim, make_task

from micropush.config import make
from micropush.rollout import run_episode

GOLDEN = Path(__file__).parent / "golden" / "pid_clover_poiseuille_seed3.csv"
COLUMNS = ["step", "robot_x", "robot_y", "cell_x", "cell_y", "waypoint", "cte", "u_x", "u_y", "flow_speed"]


def trajectory() -> pd.DataFrame:
    task = make_task(make_sim(flow=make("flow", "poiseuille")), make("curve", "clover"), max_steps=400)
    _, trace = run_episode(task, make_controller("pid"), seed=3)
    return pd.DataFrame(trace)[COLUMNS]


def test_golden_trajectory():
    got = trajectory()
    if os.environ.get("MICROPUSH_REGEN_GOLDEN"):
        GOLDEN.parent.mkdir(exist_ok=True)
        got.to_csv(GOLDEN, index=False, float_format="%.12g")
    want = pd.read_csv(GOLDEN)
    assert len(got) == len(want) == 400
    pd.testing.assert_frame_equal(got, want, check_exact=False, rtol=1e-8, atol=1e-8, check_dtype=False)
