"""The perception study's estimates: paired against state sensing on the seeds both ran."""

import numpy as np
import pandas as pd
import pytest

from analysis.perception import STATE, optics_summary, summary


def episodes():
    rows = []
    rng = np.random.default_rng(0)
    for contender in ("pid", "mpc"):
        for scale in (1.0, 1.5):
            for view, fps, lat in ((STATE, np.nan, np.nan), ("view_camera_60fps_lat0", 60.0, 0),
                                   ("view_camera_24fps_lat3", 24.0, 3)):
                for seed in range(20):
                    # the camera at 24 fps, 3 frames late, loses every seed the state run won with seed % 4 == 0
                    lost = view.endswith("lat3") and seed % 4 == 0
                    rows.append({"contender": contender, "flow.scale": scale, "perception": view, "seed": seed,
                                 "simulator.dt": 1 / 60, "sensing.frame_rate": fps, "sensing.latency": lat,
                                 "success": int(not lost),
                                 "cte_mean": 1.0 + 0.1 * seed + (0.5 if view != STATE else 0.0) + 0 * rng.random()})
    return pd.DataFrame(rows)


def test_differences_are_paired_on_seeds_against_state_sensing():
    t = summary(episodes())
    assert len(t) == 2 * 2 * 3 and list(t.controller.unique()) == ["pid", "mpc"]
    late = t[(t.view == "view_camera_24fps_lat3") & (t.controller == "mpc") & (t.flow_scale == 1.5)].iloc[0]
    assert late.d_success == pytest.approx(-0.25) and late.success == pytest.approx(0.75)
    assert late.d_success_lo <= -0.25 <= late.d_success_hi
    # a constant offset of 0.5 px on every seed: the paired interval has no width
    assert late.d_cte == pytest.approx(0.5) and late.d_cte_lo == pytest.approx(0.5) and late.d_cte_hi == pytest.approx(0.5)
    state = t[t.view == STATE]
    assert state.d_success.isna().all() and (state.fps == 60).all() and (state.latency == 0).all()
    assert t.iloc[0].view == STATE  # state first, then 60 fps, then 24 fps


def test_optics_summary_averages_each_episode_account():
    df = pd.DataFrame({"perception": ["optics_a"] * 4 + ["optics_b"] * 4, "success": [1] * 8,
                       **{c: [0.1] * 4 + [0.3] * 4 for c in ("track_robot_median", "track_robot_p95", "track_robot_max",
                                                           "miss_robot", "track_cell_median", "track_cell_p95",
                                                           "track_cell_max", "miss_cell")}})
    t = optics_summary(df).set_index("optics")
    assert t.loc["optics_b", "track_cell_median"] == pytest.approx(0.3) and t.loc["optics_a", "n"] == 4
