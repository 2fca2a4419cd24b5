"""The served controller's round trip over loopback, beside a no-op server (the baseline), in one run.

Every process is pinned to one core (core 0): the server and its client share it, as on a rig
PC whose other cores are busy. For each of noop (the same socket and msgpack framing, a fixed
reply: no task, no controller), pid, mpc and resrl, a client sends the frames of a recorded
closed-loop MPC episode (the states a controller meets while pushing), resetting the episode when
it ends, and times each request's round trip (send to reply, monotonic clock):

- unpaced: back to back, `--frames` requests;
- paced at 60 Hz: one request per frame tick for `--paced-s` seconds (steady clock).

It prints p50, p99 and max (ms), lost or reordered `seq`, and then the rig emulator in real time
against the residual for about `--minutes` of frames at 60 fps (`sensing=state`) and at the rig's
24 fps (`sensing=camera sensing.frame_rate=24`): the share of frames whose reply missed the
frame's deadline. Goal on an idle machine: paced p50 <= 1 ms and p99 <= 5 ms for mpc and resrl, no
lost or reordered seq, misses <= 0.5%.
"""

from __future__ import annotations

import argparse
import os
import socket
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import pandas as pd

ROOT = Path(__file__).resolve().parent.parent
CORE = {0}
SHORT = os.environ.get("MICROPUSH_BENCH_SHORT") == "1"  # a few frames: the tests run every benchmark so
EPISODE = ["task.max_steps=60"] if SHORT else []        # the recorded episode's task, on both sides


def pin() -> None:
    os.sched_setaffinity(0, CORE)


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def noop_server(port: int) -> None:
    """The baseline: decode, check and answer with a fixed reply, on the same REP socket."""
    import zmq

    from micropush.rig import protocol

    sock = zmq.Context().socket(zmq.REP)
    sock.bind(f"tcp://127.0.0.1:{port}")
    print("micropush.serve: noop", flush=True)
    while True:
        msg, fmt = protocol.decode(sock.recv())
        req = protocol.parse(msg)
        reply = {"v": protocol.VERSION, "seq": req.get("seq"), "u": [0.0, 0.0], "heading": 0.0, "freq": 0.0,
                 "phase": "", "waypoint": 0, "done": False, "outcome": None, "ok": True, "token": "noop"}
        sock.send(protocol.encode(reply, fmt))


def start(controller: str, port: int, record: Path, *overrides) -> subprocess.Popen:
    if controller == "noop":
        cmd = [sys.executable, "-u", __file__, "--noop-server", str(port)]
    else:
        cmd = [sys.executable, "-u", "-m", "micropush.serve", f"controller={controller}", *overrides,
               f"serve.bind=tcp://127.0.0.1:{port}", f"serve.record={record}"]
    p = subprocess.Popen(cmd, cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, preexec_fn=pin)
    line = p.stdout.readline()
    if "micropush.serve" not in line:
        raise RuntimeError(line + p.stdout.read())
    return p


def stop(p: subprocess.Popen) -> None:
    p.terminate()
    try:
        p.wait(timeout=10)
    except subprocess.TimeoutExpired:
        p.kill()
        p.wait()


def frames_of(record_dir: Path) -> tuple[list[dict], int]:
    """The step requests of the first recorded episode, and its seed."""
    from micropush.replay import requests
    from micropush.rig import recording

    df, meta = recording.read(sorted(record_dir.glob("episode_*.parquet"))[0])
    return requests(df), int(meta["seed"])


def rounds(port: int, frames: list[dict], seed: int, count: int | None, seconds: float | None,
           token: str | None = None) -> dict:
    """Round trips of `count` back-to-back requests, or one per 1/60 s tick for `seconds`; `token`:
    the episode this client owns already (one client owns an episode: a reset without it is refused
    while that episode runs)."""
    from micropush.rig import protocol
    from micropush.rig.client import Connection

    conn = Connection(f"tcp://127.0.0.1:{port}")
    token = conn.request({"v": protocol.VERSION, "type": "reset", "seed": seed, **({"token": token} if token else {})},
                         10.0)["token"]
    rtt, lost, k, sent = [], 0, 0, 0
    start = time.monotonic()
    tick = 1.0 / 60.0
    try:
        while (count is not None and sent < count) or (seconds is not None and time.monotonic() - start < seconds):
            if seconds is not None:
                wait = start + sent * tick - time.monotonic()
                if wait > 0:
                    time.sleep(wait)
            msg = {**frames[k], "token": token}
            t0 = time.monotonic()
            conn.send(msg)
            reply = conn.recv(t0 + 5.0)
            rtt.append(time.monotonic() - t0)
            sent += 1
            if reply is None or reply.get("seq") != msg["seq"]:
                lost += 1
            k += 1
            if k == len(frames) or (reply or {}).get("done") or (reply or {}).get("code") == "ended":
                token = conn.request({"v": protocol.VERSION, "type": "reset", "seed": seed, "token": token}, 10.0)["token"]
                k = 0
    finally:
        conn.close()
    ms = np.asarray(rtt) * 1e3
    return {"requests": sent, "p50_ms": float(np.median(ms)), "p99_ms": float(np.percentile(ms, 99)),
            "max_ms": float(ms.max()), "lost_or_reordered": lost, "token": token}


def emulate(controller: str, minutes: float, sensing: list[str], tmp: Path, episode_s: float) -> dict:
    """The rig emulator in real time against a served controller: episodes back to back, as many
    as last `minutes` at `episode_s` seconds each (the recorded MPC episode's length)."""
    port = free_port()
    name = f"{controller}_{'_'.join(s.replace('=', '-') for s in sensing) or 'state'}"
    rate = 24.0 if any("frame_rate=24" in s for s in sensing) else 60.0
    episodes = max(1, int(np.ceil(minutes * 60.0 / episode_s)))
    overrides = [*sensing, f"eval.episodes={episodes}"]
    server = start(controller, port, tmp / f"serve_{name}", *overrides)
    try:
        cmd = [sys.executable, "-m", "micropush.rig", f"controller={controller}", *overrides,
               f"rig.server=tcp://127.0.0.1:{port}", f"rig.out={tmp / f'rig_{name}'}"]
        p = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True, preexec_fn=pin, timeout=3600)
        if p.returncode != 0:
            raise RuntimeError(p.stdout + p.stderr)
    finally:
        stop(server)
    rig = pd.read_csv(tmp / f"rig_{name}" / "rig.csv")
    return {"controller": controller, "fps": rate, "episodes": len(rig), "frames": int(rig.frames.sum()),
            "minutes": float(rig.wall_s.sum()) / 60.0, "zeroed": int(rig.zeroed.sum()),
            "late": int(rig.late.sum()), "late_pct": 100.0 * rig.late.sum() / rig.frames.sum(),
            "rtt_p50_ms": float(rig.rtt_p50_ms.median()), "rtt_p99_ms": float(rig.rtt_p99_ms.max())}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--noop-server", type=int, help=argparse.SUPPRESS)
    ap.add_argument("--frames", type=int, default=20 if SHORT else 3000, help="unpaced requests per controller")
    ap.add_argument("--paced-s", type=float, default=0.5 if SHORT else 30.0, help="seconds paced at 60 Hz per controller")
    ap.add_argument("--minutes", type=float, default=0.0 if SHORT else 5.0,
                    help="minutes of emulated frames per deadline run (0: none)")
    a = ap.parse_args()
    if a.noop_server is not None:
        noop_server(a.noop_server)
        return
    pin()
    with tempfile.TemporaryDirectory() as d:
        tmp = Path(d)
        # the frames: one closed-loop MPC episode, recorded by the server in lockstep
        port = free_port()
        server = start("mpc", port, tmp / "frames", *EPISODE)
        try:
            subprocess.run([sys.executable, "-m", "micropush.rig", "controller=mpc", "eval.episodes=1", "--lockstep", *EPISODE,
                            f"rig.server=tcp://127.0.0.1:{port}", f"rig.out={tmp / 'frames_rig'}"], cwd=ROOT,
                           check=True, capture_output=True, preexec_fn=pin, timeout=600)
        finally:
            stop(server)
        frames, seed = frames_of(tmp / "frames")
        print(f"round trip over loopback, client and server on core 0; frames of a {len(frames)}-frame closed-loop "
              f"MPC episode (seed {seed})")
        rows = []
        for controller in ("noop", "pid", "mpc", "resrl"):
            port = free_port()
            server = start(controller, port, tmp / f"rt_{controller}")
            try:
                token = None
                for mode, kw in (("unpaced", {"count": a.frames, "seconds": None}),
                                 ("paced 60 Hz", {"count": None, "seconds": a.paced_s})):
                    r = rounds(port, frames, seed, token=token, **kw)
                    token = r.pop("token")
                    rows.append({"controller": controller, "mode": mode, **r})
            finally:
                stop(server)
        table = pd.DataFrame(rows)
        print(table.to_string(index=False, float_format=lambda x: f"{x:.3f}"))
        base = table[table.controller == "noop"].set_index("mode")
        for mode in ("unpaced", "paced 60 Hz"):
            for c in ("pid", "mpc", "resrl"):
                r = table[(table.controller == c) & (table["mode"] == mode)].iloc[0]
                print(f"{mode:>12} {c:>5}: p50 {r.p50_ms:.3f} ms = noop {base.loc[mode, 'p50_ms']:.3f} + "
                      f"{r.p50_ms - base.loc[mode, 'p50_ms']:.3f} ms")
        if a.minutes > 0:
            print(f"\nthe rig emulator in real time against the residual (the heaviest controller), about "
                  f"{a.minutes:g} min of frames at each rate, on core 0 with its server")
            runs = [emulate("resrl", a.minutes, s, tmp, len(frames) / 60.0)
                    for s in ([], ["sensing=camera", "sensing.frame_rate=24"])]
            print(pd.DataFrame(runs).to_string(index=False, float_format=lambda x: f"{x:.3f}"))


if __name__ == "__main__":
    main()
