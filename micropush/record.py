"""A run's episodes as recordings: what a rig would have recorded of them (docs/rig.md, Contract 1).

    python -m micropush.record RUN_DIR [--seed N ...] [-o DIR]

Per seed of the run's trace.parquet, one recording `<DIR>/seed_<seed>.parquet` (DIR defaults to
RUN_DIR/recordings) and its JSON sidecar: one row per control step with the time, the positions
the controller saw (a camera's tracked ones under sensing=camera), whether each object was detected,
and the field command applied from that frame until the next as heading (rad) and rolling
frequency (Hz, the command's speed over simulator.k_f): the command sent, before the plant's
latency, as a rig logs it; also the planar command (u_x, u_y), the measured flow speed during
that frame and the active waypoint. The last frame's command is NaN: the episode ended.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import pandas as pd
from omegaconf import OmegaConf

from micropush.rig import recording
from micropush.sim.actuation import SpeedMap


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m micropush.record", description=__doc__.split("\n\n")[0])
    p.add_argument("run", metavar="RUN_DIR")
    p.add_argument("--seed", type=int, nargs="*", help="the seeds to write (default: every seed of the trace)")
    p.add_argument("-o", "--out", type=Path, help="where the recordings go (default RUN_DIR/recordings)")
    a = p.parse_args(argv)
    run = Path(a.run)
    trace_file, config_file = run / "trace.parquet", run / ".hydra" / "config.yaml"
    try:
        for f, what in ((trace_file, "a trace.parquet (eval.trace=true)"), (config_file, "its .hydra/config.yaml")):
            if not f.is_file():
                raise ValueError(f"RUN_DIR={str(run)!r} is not allowed: it has no {what}")
        trace = pd.read_parquet(trace_file)
        missing = [c for c in ("seen_robot_x", "robot_ok", "sent_x", "step", "seed") if c not in trace]
        if missing:
            raise ValueError(f"{trace_file} is not allowed: its trace lacks {', '.join(missing)} (written by an older "
                             "micropush; rerun the run)")
        cfg = OmegaConf.load(config_file)
        seeds = sorted(trace.seed.unique()) if a.seed is None else a.seed
        unknown = sorted(set(seeds) - set(trace.seed.unique()))
        if unknown:
            raise ValueError(f"--seed {unknown[0]} is not allowed: the trace holds seeds "
                             f"{', '.join(map(str, sorted(trace.seed.unique())))}")
        meta = recording.sidecar_meta(cfg, {"kind": "micropush.record", "run": str(run)})
        out = a.out or run / "recordings"
        said = []
        for seed in seeds:
            ep = trace[trace.seed == seed]
            if "invalid" in ep and ep["invalid"].astype(bool).any():
                # an invalid episode's last step holds no state to record: the steps before it are
                ep = ep[~ep["invalid"].astype(bool)]
                said.append(f"seed {int(seed)}: its episode ended invalid (a command or state not finite): the "
                            f"{len(ep)} step(s) before its last recorded")
            if ep.empty:
                said.append(f"seed {int(seed)}: no step before its invalid one; not recorded")
                continue
            rows = recording.from_trace(ep, SpeedMap.of(cfg.simulator))
            recording.write(rows, out / f"seed_{int(seed):04d}.parquet", {**meta, "seed": int(seed)})
    except (ValueError, recording.RecordingError) as e:
        print(f"micropush: error: {e}", file=sys.stderr)
        return 2
    for line in said:
        print(line)
    print(f"wrote {len(seeds) - sum('not recorded' in x for x in said)} recording(s) into {out} at {meta['frame_rate']:g} fps")
    return 0


if __name__ == "__main__":
    sys.exit(main())
