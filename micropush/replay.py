"""Replay a served episode's recording to a server and diff its replies against the recorded commands.

    python -m micropush.replay RECORDING --server tcp://127.0.0.1:5555 [--tol 0] [--keys DIR]

RECORDING is one episode as `python -m micropush.serve` records it (serve.record/episode_<n>.parquet
with its sidecar: every request's positions, time, detections and flow, and the command replied).
The episode's seed (from the sidecar) resets the server, every row is sent as its step request,
and each reply's command is compared with the recorded one: the golden test of a deployed
controller. Exit 0 when every |u - u_recorded| (px/s, per component) is within `--tol` (default
0: bit for bit), 1 otherwise, 2 for an input that cannot be replayed.
"""

from __future__ import annotations

import argparse
import math
import sys

import numpy as np


def requests(df, token: str | None = None) -> list[dict]:
    """The recording's rows as step requests of the episode `token` (a missed object's position
    as null)."""
    from micropush.rig import protocol

    out = []
    for row in df.itertuples(index=False):
        msg = {"v": protocol.VERSION, "type": "step", "token": token, "seq": int(row.frame), "t": float(row.t),
               "robot_ok": bool(row.robot_ok), "cell_ok": bool(row.cell_ok)}
        for name in ("robot", "cell"):
            x, y = float(getattr(row, f"{name}_x")), float(getattr(row, f"{name}_y"))
            msg[name] = [x, y] if math.isfinite(x) and math.isfinite(y) else None
        flow = getattr(row, "flow_speed", math.nan)
        if flow is not None and math.isfinite(float(flow)):
            msg["flow_speed"] = float(flow)
        out.append(msg)
    return out


def replay(path: str, server: str, keys: str | None = None, timeout_s: float = 10.0) -> dict:
    """Send the recording to the server; returns {rows, compared, max_diff, first, outcome, server}."""
    from micropush.rig import protocol, recording
    from micropush.rig.client import Connection

    df, meta = recording.read(path)
    for col in ("u_x", "u_y"):
        if col not in df:
            raise recording.RecordingError(f"{path} is not allowed: it has no {col} (replay needs the commands a "
                                           "server replied: a serve.record episode)")
    if meta.get("seed") is None:
        raise recording.RecordingError(f"{path} is not allowed: its sidecar names no seed to reset the server with")
    conn = Connection(server, keys)
    try:
        info = conn.request({"v": protocol.VERSION, "type": "info"}, timeout_s)
        token = conn.request({"v": protocol.VERSION, "type": "reset", "seed": int(meta["seed"])}, timeout_s)["token"]
        recorded = df[["u_x", "u_y"]].to_numpy(dtype=float)
        diffs, first, outcome = [], None, None
        for k, msg in enumerate(requests(df, token)):
            reply = conn.request(msg, timeout_s)
            if "error" in reply:
                raise recording.RecordingError(f"{path} row {k}: the server refused it: {reply['error']}")
            if not np.isfinite(recorded[k]).all():
                continue  # no command was recorded for this frame
            d = float(np.abs(np.asarray(reply["u"], dtype=float) - recorded[k]).max())
            diffs.append(d)
            if d > 0 and first is None:
                first = (k, list(recorded[k]), reply["u"])
            if reply.get("done"):
                outcome = reply.get("outcome")
                break
    finally:
        conn.close()
    return {"rows": len(df), "compared": len(diffs), "max_diff": max(diffs) if diffs else math.nan, "first": first,
            "outcome": outcome, "recorded_outcome": meta.get("outcome"), "server": info.get("controller")}


def main(argv: list[str] | None = None) -> int:
    from micropush.rig.client import ServerError
    from micropush.rig.recording import RecordingError

    p = argparse.ArgumentParser(prog="python -m micropush.replay", description=__doc__.split("\n\n")[0])
    p.add_argument("recording")
    p.add_argument("--server", default="tcp://127.0.0.1:5555")
    p.add_argument("--tol", type=float, default=0.0, help="allowed |u - u_recorded| per component, px/s (0: bit for bit)")
    p.add_argument("--keys", help="CurveZMQ keys: a directory with server.key, client.key, client.key_secret")
    p.add_argument("--timeout", type=float, default=10.0, help="seconds to wait for each reply")
    a = p.parse_args(argv)
    if not (a.tol >= 0 and math.isfinite(a.tol)):
        print(f"micropush: error: --tol {a.tol} is not allowed: must be a finite number >= 0", file=sys.stderr)
        return 2
    try:
        r = replay(a.recording, a.server, a.keys, a.timeout)
    except (RecordingError, ServerError, OSError) as e:
        print(f"micropush: error: {e}", file=sys.stderr)
        return 2
    ok = r["max_diff"] <= a.tol and r["outcome"] == r["recorded_outcome"]
    print(f"replayed {r['compared']} of {r['rows']} frames to {r['server']} at {a.server}: max |u - u_recorded| = "
          f"{r['max_diff']:.3g} px/s (tolerance {a.tol:g}); outcome {r['outcome']} (recorded {r['recorded_outcome']})"
          + ("" if r["first"] is None else f"; first difference at row {r['first'][0]}: recorded {r['first'][1]}, "
             f"replied {r['first'][2]}"))
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
