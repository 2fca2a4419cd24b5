"""The lab's MagScope workbooks in and out, and their action sheets replayed through the simulator.

    python -m micropush.magscope import WORKBOOK.xlsx -o recording.parquet [--px-size 0.345] [--fps F]
        [--origin X_UM Y_UM] [--y-up] [--robot 1] [--cell 1]
    python -m micropush.magscope export RECORDING -o WORKBOOK.xlsx
    python -m micropush.magscope replay WORKBOOK.xlsx -o recording.parquet [--seed 0] [overrides ...]

import: the workbook as a recording (docs/rig.md, Contract 1), printing what it assumed (units,
frame rate, origin, the y flip). export: a recording as a workbook in the same format, um and
image frame. replay: the workbook's "Magnetic Field Actions", one row per frame as the lab's
"Apply Excel Actions" does, applied to the simulator (Hydra overrides of the run's config pick
it: simulator=rig_calibrated flow=none ...; default flow=none: a workbook records no flow) from
the workbook's first robot and cell positions; writes what the simulated camera saw, as a
recording beside the commands. A refused input writes nothing.
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

import numpy as np
import pandas as pd

from micropush.rig import magscope, recording
from micropush.task.curves import UM_PER_PX


def parse(argv):
    p = argparse.ArgumentParser(prog="python -m micropush.magscope", description=__doc__.split("\n\n")[0])
    sub = p.add_subparsers(dest="command", required=True)
    for name in ("import", "replay"):
        s = sub.add_parser(name)
        s.add_argument("workbook")
        s.add_argument("-o", "--output", required=True)
        s.add_argument("--px-size", type=float, default=UM_PER_PX, help="um per simulator px (default 0.345)")
        s.add_argument("--fps", type=float, default=None, help="frame rate, Hz (default: from the time column)")
        s.add_argument("--origin", type=float, nargs=2, default=None, metavar=("X_UM", "Y_UM"))
        s.add_argument("--y-up", action="store_true", help="the workbook's y and Alpha already point up")
        s.add_argument("--robot", type=int, default=1)
        s.add_argument("--cell", type=int, default=1)
        if name == "replay":
            s.add_argument("--seed", type=int, default=0)
    s = sub.add_parser("export")
    s.add_argument("recording")
    s.add_argument("-o", "--output", required=True)
    a, rest = p.parse_known_args(argv)
    # replay's Hydra overrides (key=value) may come anywhere after the workbook
    bad = [r for r in rest if a.command != "replay" or "=" not in r or r.startswith("-")]
    if bad:
        p.error(f"unrecognized arguments: {' '.join(bad)}")
    a.overrides = rest
    return a


def check(a) -> None:
    if a.command != "export" and not (math.isfinite(a.px_size) and a.px_size > 0):
        raise ValueError(f"--px-size={a.px_size!r} is not allowed: must be > 0 (um per px)")
    if getattr(a, "fps", None) is not None and not (math.isfinite(a.fps) and 0 < a.fps <= 10000):
        raise ValueError(f"--fps={a.fps!r} is not allowed: must be in (0, 10000] Hz")
    suffixes = (".xlsx",) if a.command == "export" else recording.SUFFIXES
    if Path(a.output).suffix not in suffixes:
        raise ValueError(f"-o {a.output!r} is not allowed: must end in {' or '.join(suffixes)}")


def replay(rows: pd.DataFrame, meta: dict, overrides: list[str], seed: int) -> tuple[pd.DataFrame, dict]:
    """The action sheet's commands applied to the configured simulator, one per frame."""
    from hydra.utils import instantiate

    from micropush.config import compose_config
    from micropush.schema import validate

    if not any(o.split("=", 1)[0].lstrip("+") == "flow" for o in overrides):
        overrides = ["flow=none", *overrides]
    try:
        cfg = compose_config(overrides)
    except Exception as e:  # noqa: BLE001 - Hydra's composition errors span lines
        from micropush.config import one_line

        raise ValueError(one_line(e)) from None
    validate(cfg)
    sim_cfg = cfg.simulator
    fps = float(meta["frame_rate"])
    dt = 1.0 / fps
    if dt < float(sim_cfg.dt) * (1 - 1e-9):
        raise ValueError(f"the workbook's frame rate {fps:g} fps is not allowed: above the simulator's control rate "
                         f"{1 / float(sim_cfg.dt):g} Hz")
    n_sub = max(1, round(int(sim_cfg.n_sub) * dt / float(sim_cfg.dt)))
    sim = instantiate(sim_cfg, flow=instantiate(cfg.flow), dt=dt, n_sub=n_sub)
    first = rows[rows.robot_ok & rows.cell_ok]
    if first.empty:
        raise ValueError("the workbook is not allowed for a replay: no frame has both the robot and the cell")
    r0 = first[["robot_x", "robot_y"]].iloc[0].to_numpy(float)
    c0 = first[["cell_x", "cell_y"]].iloc[0].to_numpy(float)
    obs = sim.reset(r0, c0, np.random.default_rng(seed))
    out = []
    freq, heading = np.nan_to_num(rows.freq.to_numpy(float)), np.nan_to_num(rows.heading.to_numpy(float))
    clipped = 0
    for k in range(len(rows)):
        speed = sim.k_f * freq[k]
        clipped += speed > sim.v_max
        u = speed * np.array((math.cos(heading[k]), math.sin(heading[k])))
        out.append({"t": k * dt, "frame": int(rows.frame.iloc[k]), "robot_x": obs.p_r[0], "robot_y": obs.p_r[1],
                    "cell_x": obs.p_c[0], "cell_y": obs.p_c[1], "robot_ok": obs.robot_ok, "cell_ok": obs.cell_ok,
                    "heading": heading[k], "freq": freq[k], "flow_speed": sim.flow.speed})
        sim.step(u)
        obs = sim.observe()
        if sim.non_finite():
            raise ValueError(f"the replay is not allowed to go on: the simulated {sim.non_finite()} is not finite at frame {k}")
    info = {**meta, "source": {"kind": "micropush.magscope replay", "workbook": meta["source"]["workbook"],
                               "overrides": overrides, "seed": seed, "clipped_frames": int(clipped)},
            "robot_radius": float(sim_cfg.robot_radius), "cell_radius": float(sim_cfg.cell_radius),
            "channel": {k: float(cfg.flow[k]) for k in ("half_width", "centreline_y", "axis_deg")}}
    return pd.DataFrame(out), info


def main(argv: list[str] | None = None) -> int:
    a = parse(argv)
    try:
        check(a)
        if a.command == "export":
            df, meta = recording.read(a.recording)
            magscope.write_workbook(df, meta, a.output)
            print(f"wrote {a.output}: {len(df)} frames")
            return 0
        rows, meta, said = magscope.read_workbook(a.workbook, a.px_size, a.fps, tuple(a.origin) if a.origin else None,
                                                  a.y_up, a.robot, a.cell)
        recording.check(rows, f"workbook {a.workbook!r}")
        if a.command == "replay":
            rows, meta = replay(rows, meta, a.overrides, a.seed)
        recording.write(rows, a.output, meta)
    except (ValueError, recording.RecordingError) as e:
        print(f"micropush: error: {e}", file=sys.stderr)
        return 2
    for line in said:
        print(f"assumed: {line}")
    print(f"wrote {a.output}: {len(rows)} frames at {meta['frame_rate']:.4g} fps")
    return 0


if __name__ == "__main__":
    sys.exit(main())
