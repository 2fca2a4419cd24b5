"""The learning-curve study: snapshots named by their training, gains paired with the MPC, and
the step from which the final gain is reached."""

import numpy as np
import pandas as pd

from analysis.learning_curve import snapshots, table


def rows(policy, steps, success_by_seed, curves=("clover", "square", "circle"), scales=(1.5, 2.0)):
    out = []
    for curve in curves:
        for scale in scales:
            for seed, s in enumerate(success_by_seed):
                out.append({"controller.policy": policy, "policy.steps": steps, "curve": curve, "flow.scale": scale,
                            "seed": seed, "success": float(s)})
    return pd.DataFrame(out)


def test_gains_are_paired_with_the_mpc_and_the_final_gain_is_reached_where_it_stays():
    rng = np.random.default_rng(0)
    mpc = rng.random(20) < 0.5
    better = mpc | (rng.random(20) < 0.6)  # the MPC's successes and more
    frames = []
    for seed in (0, 1):
        for steps, success in ((50000, mpc), (100000, better), (200000, mpc), (300000, better), (400000, better)):
            frames.append(rows(f"runs/train/stress_a030_fast_s{seed}/snapshots/step_{steps:07d}.pt", steps, success))
    snaps = snapshots(pd.concat(frames, ignore_index=True))
    assert set(snaps.contender) == {"stress_a030_fast_s0", "stress_a030_fast_s1"} and set(snaps.method) == {"stress_a030_fast"}
    base = snapshots(rows("runs/train/mpc/snapshots/x.pt", 0, mpc)).assign(contender="mpc")
    t = table(snaps, {"mpc": base, "mpc_stress": base})
    assert list(t.steps) == [50000, 100000, 200000, 300000, 400000] and set(t.runs) == {2}
    gain = (better.mean() - mpc.mean())
    assert t.gain.tolist() == [0.0, gain, 0.0, gain, gain]  # paired on the seeds: exactly the difference
    # 100k has the final gain but loses it at 200k: reached from 300k on
    assert t.reached.tolist() == [False, False, False, True, False]
