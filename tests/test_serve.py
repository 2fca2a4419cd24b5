"""The controller on the wire: micropush.serve, the rig emulator, replay, and their faults.

Every test talks over real ZeroMQ sockets on 127.0.0.1 (a server in a thread, or the real CLI in
a subprocess, always stopped by the test within a bounded time).
"""

from __future__ import annotations

import json
import math
import os
import shutil
import signal
import socket
import subprocess
import sys
import threading
import time
from contextlib import contextmanager
from pathlib import Path

import msgpack
import numpy as np
import pandas as pd
import pytest
import zmq

from micropush.rig import protocol, recording
from micropush.rig.client import Connection
from micropush.rig.entry import ServeError, compose
from micropush.serve import make_keys, serve

ROOT = Path(__file__).resolve().parent.parent
V = protocol.VERSION
SHORT = ["eval.episodes=2", "task.max_steps=400"]  # episodes of at most 400 frames (6.7 s of plant time)


@contextmanager
def served(overrides: list[str], record: Path, handle: dict | None = None):
    """A server of `overrides` in a thread on a free loopback port; yields its endpoint. `handle`
    gets its stop event and thread (a test that stops it early)."""
    cfg, choices = compose([*overrides, "serve.bind=tcp://127.0.0.1:*", f"serve.record={record}"], "serve")
    ready, stop = [], threading.Event()
    thread = threading.Thread(target=serve, args=(cfg, choices, ready.append, stop), daemon=True)
    thread.start()
    if handle is not None:
        handle.update(stop=stop, thread=thread)
    deadline = time.monotonic() + 60
    while not ready and thread.is_alive() and time.monotonic() < deadline:
        time.sleep(0.02)
    assert ready, "the server did not bind"
    try:
        yield ready[0]
    finally:
        stop.set()
        thread.join(timeout=10)
        assert not thread.is_alive(), "the server thread did not stop"


def req_socket(endpoint: str, **curve):
    s = zmq.Context.instance().socket(zmq.REQ)
    s.setsockopt(zmq.LINGER, 0)
    s.setsockopt(zmq.RCVTIMEO, 5000)
    for k, v in curve.items():
        setattr(s, k, v)
    s.connect(endpoint)
    return s


def ask(sock, msg) -> dict:
    sock.send(msg if isinstance(msg, bytes) else msgpack.packb(msg))
    reply = sock.recv()
    return json.loads(reply) if reply[:1] == b"{" else msgpack.unpackb(reply)


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def spawn(seed: int = 0, *overrides) -> tuple[list[float], list[float]]:
    """Where episode `seed` starts the robot and the cell (px): positions that keep it going."""
    from micropush.build import build_task
    from micropush.config import compose_config
    from micropush.seeding import episode_rngs

    obs = build_task(compose_config(["controller=pid", *overrides])).reset(episode_rngs(seed)[0])
    return [float(x) for x in obs.p_r], [float(x) for x in obs.p_c]


def run_cli(*args, timeout=300) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", *args], capture_output=True, text=True, cwd=ROOT, timeout=timeout)


@pytest.fixture(scope="module")
def lockstep(tmp_path_factory):
    """For pid, mpc and resrl: the in-process task.judge=seen run and the emulated one (lockstep)
    against a served controller, and the server's recordings."""
    from micropush.rig.emulator import emulate

    base = tmp_path_factory.mktemp("lockstep")
    out = {}
    for controller in ("pid", "mpc", "resrl"):
        overrides = [f"controller={controller}", *SHORT]
        inproc = base / f"{controller}_run"
        p = run_cli("micropush.run", *overrides, "task.judge=seen", f"hydra.run.dir={inproc}")
        assert p.returncode == 0, p.stderr
        with served(overrides, base / f"{controller}_served") as endpoint:
            cfg, choices = compose([*overrides, "rig.lockstep=true", f"rig.server={endpoint}",
                                    f"rig.out={base / f'{controller}_rig'}"], "rig")
            emulate(cfg, choices)
        out[controller] = (inproc, base / f"{controller}_rig", base / f"{controller}_served")
    return out


@pytest.mark.parametrize("controller", ["pid", "mpc", "resrl"])
def test_lockstep_emulation_equals_the_in_process_run(lockstep, controller):
    inproc, rig, _ = lockstep[controller]
    assert (rig / "episodes.csv").read_bytes() == (inproc / "episodes.csv").read_bytes()
    assert (rig / "trace.parquet").read_bytes() == (inproc / "trace.parquet").read_bytes()
    timing = pd.read_csv(rig / "rig.csv")
    assert timing.server_agrees.all() and (timing.late == 0).all()
    # the rig's recordings are what micropush.record writes of the same run
    assert sorted(p.name for p in (rig / "recordings").glob("*.parquet")) == ["seed_0000.parquet", "seed_0001.parquet"]


def test_a_lockstep_rig_whose_server_dies_keeps_its_episodes_and_resumes(lockstep, tmp_path, monkeypatch):
    """The server stops before the second episode: the rig writes the first, says how to finish in
    one line; rig.resume=true against a new server runs the second only, and the run is the
    uninterrupted one byte for byte."""
    from micropush.rig import emulator

    inproc, _, _ = lockstep["pid"]
    overrides = ["controller=pid", *SHORT]
    handle, real = {}, emulator._episode

    def dies_before_seed_1(task, remote, seed, *args):
        if seed == 1:
            handle["stop"].set()
            handle["thread"].join(timeout=10)
        return real(task, remote, seed, *args)

    monkeypatch.setattr(emulator, "_episode", dies_before_seed_1)
    rig = tmp_path / "rig"
    with served(overrides, tmp_path / "rec1", handle) as endpoint:
        cfg, choices = compose([*overrides, "rig.lockstep=true", "rig.timeout_s=2", f"rig.server={endpoint}",
                                f"rig.out={rig}"], "rig")
        with pytest.raises(emulator.EmulatorError, match=rf"kept 1 of 2 episodes in {rig} .* rerun with "
                                                         rf"rig.resume=true rig.out={rig}$"):
            emulator.emulate(cfg, choices)
    assert len(pd.read_csv(rig / "episodes.csv")) == 1 and len(pd.read_csv(rig / "rig.csv")) == 1
    monkeypatch.setattr(emulator, "_episode", real)
    ran = []
    monkeypatch.setattr(emulator, "_episode", lambda task, remote, seed, *a: ran.append(seed) or real(task, remote, seed, *a))
    with served(overrides, tmp_path / "rec2") as endpoint:
        cfg, choices = compose([*overrides, "rig.lockstep=true", f"rig.server={endpoint}", f"rig.out={rig}",
                                "rig.resume=true"], "rig")
        emulator.emulate(cfg, choices)
    assert ran == [1]
    assert (rig / "episodes.csv").read_bytes() == (inproc / "episodes.csv").read_bytes()
    assert (rig / "trace.parquet").read_bytes() == (inproc / "trace.parquet").read_bytes()
    assert pd.read_csv(rig / "rig.csv").seed.tolist() == [0, 1]
    with pytest.raises(emulator.EmulatorError, match="rig.out=.* is not allowed with rig.resume=true: there is no such"):
        cfg, choices = compose([*overrides, "rig.server=tcp://127.0.0.1:1", f"rig.out={tmp_path / 'none'}",
                                "rig.resume=true", "rig.timeout_s=1"], "rig")
        emulator.emulate(cfg, choices)


@pytest.mark.parametrize("overrides", [
    ["controller=pid", "simulator.latency_steps=2", "sensing.predict=true"],
    ["controller=mpc", "controller.flow_model=observed", "sensing.observe_drift=true", "flow=poiseuille"],
], ids=["predictor", "observer"])
def test_the_served_predictor_and_observer_are_the_in_process_ones(tmp_path, overrides):
    """State sensing with the delay predictor (two steps of actuator latency), or the MPC reading
    the drift observer: the server runs them on what the rig measured and the commands it sent,
    and the lockstep run equals the in-process one byte for byte."""
    from micropush.rig.emulator import emulate

    overrides = [*overrides, "eval.episodes=1", "task.max_steps=300"]
    inproc = tmp_path / "run"
    p = run_cli("micropush.run", *overrides, "task.judge=seen", f"hydra.run.dir={inproc}")
    assert p.returncode == 0, p.stderr
    with served(overrides, tmp_path / "rec") as endpoint:
        cfg, choices = compose([*overrides, "rig.lockstep=true", f"rig.server={endpoint}", f"rig.out={tmp_path / 'rig'}"],
                               "rig")
        emulate(cfg, choices)
    assert (tmp_path / "rig" / "episodes.csv").read_bytes() == (inproc / "episodes.csv").read_bytes()
    assert (tmp_path / "rig" / "trace.parquet").read_bytes() == (inproc / "trace.parquet").read_bytes()


def test_served_episodes_are_recorded_whole(lockstep):
    _, rig, record = lockstep["mpc"]
    episodes = pd.read_csv(rig / "episodes.csv")
    files = sorted(record.glob("episode_*.parquet"))
    assert len(files) == 2
    for (_, row), f in zip(episodes.iterrows(), files):
        df, meta = recording.read(f)
        assert meta["seed"] == row.seed and meta["outcome"] == row.outcome
        assert len(df) == row.steps + 1  # every frame's request, the judged last one included
        assert df.frame.tolist() == list(range(len(df))) and (df.compute_ms > 0).all()


def test_replay_reproduces_a_served_mpc_episode_bit_for_bit(lockstep, tmp_path):
    _, _, record = lockstep["mpc"]
    episode = record / "episode_0002.parquet"
    with served(["controller=mpc", *SHORT], tmp_path / "again") as endpoint:
        from micropush.replay import replay

        r = replay(str(episode), endpoint)
    assert r["compared"] == r["rows"] and r["max_diff"] == 0.0 and r["outcome"] == r["recorded_outcome"]
    # a different controller is caught: the golden test can fail
    with served(["controller=pid", *SHORT], tmp_path / "pid") as endpoint:
        r = replay(str(episode), endpoint)
    assert r["max_diff"] > 1.0


def test_replay_reproduces_a_served_residual_episode(lockstep, tmp_path):
    _, _, record = lockstep["resrl"]
    with served(["controller=resrl", *SHORT], tmp_path / "again") as endpoint:
        from micropush.replay import replay

        r = replay(str(record / "episode_0001.parquet"), endpoint)
    assert r["compared"] == r["rows"] and r["max_diff"] <= 1e-6 and r["outcome"] == r["recorded_outcome"]


def test_a_solve_past_the_budget_falls_back_and_the_reply_says_so(tmp_path):
    robot, cell = spawn(0)
    replies = {}
    for budget in ("1000", "0.000001"):  # a second, and a nanosecond: no solve finishes in that
        with served(["controller=mpc", f"serve.budget_ms={budget}"], tmp_path / budget) as endpoint:
            s = req_socket(endpoint)
            tok = ask(s, {"v": V, "type": "reset", "seed": 0})["token"]
            replies[budget] = [ask(s, {"v": V, "type": "step", "token": tok, "seq": k, "t": k / 60, "robot": robot,
                                       "cell": cell})
                               for k in range(5)]
            s.close()
    assert not any(r["fallback"] or r["late"] for r in replies["1000"])
    assert all(r["fallback"] and r["late"] for r in replies["0.000001"])
    assert all(math.isfinite(x) for r in replies["0.000001"] for x in r["u"])  # the PID law's command


def test_replay_cli_says_what_it_compared(lockstep, tmp_path):
    _, _, record = lockstep["pid"]
    with served(["controller=pid", *SHORT], tmp_path / "s") as endpoint:
        p = run_cli("micropush.replay", str(record / "episode_0001.parquet"), "--server", endpoint, timeout=120)
    assert p.returncode == 0, p.stderr
    assert "max |u - u_recorded| = 0 px/s" in p.stdout


def malformed(rng: np.random.Generator, valid: dict) -> bytes:
    """One request that no server may accept, of a randomly chosen kind."""
    kind = int(rng.integers(12))
    m = dict(valid)
    if kind == 0:
        m.pop(str(rng.choice(["v", "type", "seq", "t", "robot", "cell"])))
    elif kind == 1:
        # a value of the wrong type for any of these (a bool is no number, null no position)
        key = str(rng.choice(["seq", "t", "robot", "cell", "robot_ok", "flow_speed"]))
        m[key] = [None, "x", {"a": 1}, [1], [1, 2, 3], 1 if key == "robot_ok" else True][int(rng.integers(6))]
    elif kind == 2:
        m[str(rng.choice(["robot", "cell"]))] = [float(rng.choice([np.nan, np.inf, -np.inf])), 1.0]
    elif kind == 3:
        m["t"] = float(rng.choice([np.nan, np.inf, -1.0]))
    elif kind == 4:
        m["v"] = int(rng.choice([0, 1, 99, -1]))
    elif kind == 5:
        m["type"] = str(rng.choice(["stop", "", "STEP", "reset!"]))
    elif kind == 6:
        m["robot"] = list(rng.random(int(rng.integers(3, 20000))))  # a huge array: too long or too large
    elif kind == 7:
        return bytes(rng.integers(0, 256, size=int(rng.integers(1, 64)), dtype=np.uint8))
    elif kind == 8:
        return msgpack.packb([m["v"], m["type"]]) if rng.random() < 0.5 else msgpack.packb(int(rng.integers(100)))
    elif kind == 9:
        return (b'{"v": 2, "type": "step", "token": "' + m["token"].encode() + b'", "seq": ' + str(m["seq"]).encode()
                + b', "t": NaN, "robot": [0, 0], "cell": [0, 0]}')
    elif kind == 10:
        m["seq"] = int(rng.integers(-5, 0))
    else:
        return msgpack.packb(m)[: int(rng.integers(1, 20))]  # truncated
    return msgpack.packb(m)


def test_a_thousand_malformed_messages_each_get_an_error_and_the_server_goes_on(tmp_path):
    rng = np.random.default_rng(7)
    robot, cell = spawn(3)
    with served(["controller=pid"], tmp_path / "rec") as endpoint:
        s = req_socket(endpoint)
        tok = ask(s, {"v": V, "type": "reset", "seed": 3})["token"]
        seq, t, errors = 0, 0.0, 0
        codes = set()
        for i in range(1000):
            if i % 100 == 0:  # a valid step now and then: the episode goes on as if nothing came between
                t += 1 / 60
                good = ask(s, {"v": V, "type": "step", "token": tok, "seq": seq, "t": t, "robot": robot, "cell": cell})
                assert "error" not in good and good["seq"] == seq
                seq += 1
            valid = {"v": V, "type": "step", "token": tok, "seq": seq, "t": t + 1 / 60, "robot": robot, "cell": cell}
            reply = ask(s, malformed(rng, valid))
            assert set(reply) <= {"v", "error", "code"} and "\n" not in reply["error"], reply
            errors += 1
            codes.add(reply["error"].split(" is not allowed")[0].split("=")[0][:20])
        assert errors == 1000 and len(codes) > 8
        # NaN in JSON text, and a multi-frame message
        s.send_multipart([b'{"v":2,"type":"info"}', b"x"])
        assert "frames" in msgpack.unpackb(s.recv())["error"]
        info = ask(s, b'{"v": 2, "type": "info"}')
        assert info["controller"] == "pid" and info["episode"] == 1
        s.close()


def test_protocol_checks_name_the_bad_field():
    with pytest.raises(protocol.ProtocolError, match=r"robot=\[nan, 1.0\] is not allowed"):
        protocol.parse({"v": V, "type": "step", "token": "a", "seq": 0, "t": 0.0, "robot": [math.nan, 1.0], "cell": [0, 0]})
    with pytest.raises(protocol.ProtocolError, match="v=1 is not allowed: this server speaks protocol version 2"):
        protocol.parse({"v": 1, "type": "info"})
    with pytest.raises(protocol.ProtocolError, match="extension type"):
        protocol.decode(msgpack.packb(msgpack.ExtType(1, b"\x80\x04N.")))  # a pickle inside an ext: refused
    with pytest.raises(protocol.ProtocolError, match="bytes is not allowed: at most 256"):
        protocol.decode(b"\x80" * 300, max_bytes=256)
    # a missed object may come without a position
    m = protocol.parse({"v": V, "type": "step", "token": "a", "seq": 0, "t": 0.0, "robot": None, "robot_ok": False,
                        "cell": [0, 0]})
    assert m["robot"] is None and m["cell"] == (0.0, 0.0)


def test_a_client_that_reconnects_mid_episode_gets_the_same_answers(tmp_path):
    (rx, ry), (cx, cy) = spawn(5)
    frames = [{"v": V, "type": "step", "seq": k, "t": k / 60, "robot": [rx + 0.01 * k, ry], "cell": [cx, cy + 0.01 * k]}
              for k in range(40)]
    with served(["controller=mpc"], tmp_path / "rec") as endpoint:
        s = req_socket(endpoint)
        tok = ask(s, {"v": V, "type": "reset", "seed": 5})["token"]
        whole = [ask(s, {**f, "token": tok})["u"] for f in frames]
        tok = ask(s, {"v": V, "type": "reset", "seed": 5, "token": tok})["token"]  # the owner restarts its episode
        parts = [ask(s, {**f, "token": tok})["u"] for f in frames[:15]]
        s.close()  # the client goes away mid-episode ...
        s = req_socket(endpoint)  # ... and comes back on a new connection, with its token
        again = ask(s, {**frames[14], "token": tok})  # a retried request: the same answer, nothing stepped twice
        assert again["resent"] and again["u"] == parts[-1]
        parts += [ask(s, {**f, "token": tok})["u"] for f in frames[15:]]
        s.close()
    assert parts == whole


def test_served_controller_speaks_json_and_hand_built_msgpack(tmp_path):
    """No Python in the framing: a request built byte by byte, as a C client builds it."""
    import struct

    def fixstr(s):
        return bytes([0xA0 | len(s)]) + s.encode()

    def f64(x):
        return b"\xcb" + struct.pack(">d", x)

    def step(token):
        return (bytes([0x87]) + fixstr("v") + b"\x02" + fixstr("type") + fixstr("step") + fixstr("token") + fixstr(token)
                + fixstr("seq") + b"\x00"
                + fixstr("t") + f64(0.0) + fixstr("robot") + b"\x92" + f64(-121.0) + f64(0.0)
                + fixstr("cell") + b"\x92" + f64(-100.0) + f64(0.0))

    with served(["controller=pid"], tmp_path / "rec") as endpoint:
        s = req_socket(endpoint)
        tok = ask(s, bytes([0x83]) + fixstr("v") + b"\x02" + fixstr("type") + fixstr("reset") + fixstr("seed") + b"\x00")["token"]
        by_hand = ask(s, step(tok))
        tok = ask(s, b'{"v": 2, "type": "reset", "seed": 0, "token": "' + tok.encode() + b'"}')["token"]
        s.send(json.dumps({"v": V, "type": "step", "token": tok, "seq": 0, "t": 0.0, "robot": [-121.0, 0.0],
                           "cell": [-100.0, 0.0]}).encode())
        as_json = json.loads(s.recv())
        s.close()
    assert by_hand["u"] == as_json["u"] and by_hand["seq"] == 0 and by_hand["phase"]


@pytest.mark.skipif(shutil.which("cc") is None, reason="no C compiler on this machine")
def test_the_c_client_gets_the_recorded_commands(lockstep, tmp_path):
    exe = tmp_path / "zmtp_client"
    build = subprocess.run(["cc", "-O2", "-Wall", "-Werror", "-o", str(exe), str(ROOT / "docs/clients/zmtp_client.c")],
                           capture_output=True, text=True, timeout=120)
    assert build.returncode == 0, build.stderr
    _, _, record = lockstep["mpc"]
    df, meta = recording.read(record / "episode_0001.parquet")
    df = df.head(60)
    frames = "".join(f"{r.frame} {r.t!r} {r.robot_x!r} {r.robot_y!r} {r.cell_x!r} {r.cell_y!r}\n" for r in df.itertuples())
    with served(["controller=mpc", *SHORT], tmp_path / "rec") as endpoint:
        port = endpoint.rsplit(":", 1)[1]
        p = subprocess.run([str(exe), "127.0.0.1", port, str(meta["seed"])], input=frames, capture_output=True, text=True,
                           timeout=60)
    assert p.returncode == 0, p.stderr
    got = np.array([[float(x) for x in line.split()[1:3]] for line in p.stdout.splitlines()])
    assert got.shape == (60, 2) and (got == df[["u_x", "u_y"]].to_numpy()).all()


def test_curve_keys_admit_the_allowed_clients_only(tmp_path):
    """CurveZMQ with a ZAP allow-list: a client with a fresh key pair that knows the server's
    public key completes no handshake; a client added with --client is answered."""
    keys = tmp_path / "keys"
    assert make_keys(str(keys)) == 0
    assert oct((keys / "server.key_secret").stat().st_mode & 0o777) == "0o600"
    assert (keys / "clients" / "client.key").read_bytes() == (keys / "client.key").read_bytes()
    assert make_keys(str(keys), "second") == 0 and (keys / "clients" / "second.key").is_file()
    server_public = (keys / "server.key").read_bytes().strip()

    def unanswered(sock) -> bool:
        sock.setsockopt(zmq.RCVTIMEO, 700)
        sock.send(msgpack.packb({"v": V, "type": "info"}))
        try:
            sock.recv()
            return False
        except zmq.Again:
            return True
        finally:
            sock.close()

    with served(["controller=pid", f"serve.keys={keys}"], tmp_path / "rec") as endpoint:
        for name in ("client", "second"):
            c = Connection(endpoint, str(keys)) if name == "client" else None
            if c is None:  # the second client's own pair
                s = req_socket(endpoint, curve_serverkey=server_public,
                               curve_publickey=(keys / "second.key").read_bytes().strip(),
                               curve_secretkey=(keys / "second.key_secret").read_bytes().strip())
                assert ask(s, {"v": V, "type": "info"})["controller"] == "pid"
                s.close()
            else:
                assert c.request({"v": V, "type": "info"}, 5.0)["controller"] == "pid"
                c.close()
        stranger_public, stranger_secret = zmq.curve_keypair()
        assert unanswered(req_socket(endpoint, curve_serverkey=server_public, curve_publickey=stranger_public,
                                     curve_secretkey=stranger_secret))
        assert unanswered(req_socket(endpoint))  # no handshake without the server's key: no reply


def test_a_key_directory_without_clients_or_with_a_bad_key_is_refused(tmp_path):
    from micropush.serve import curve_keys

    keys = tmp_path / "keys"
    assert make_keys(str(keys)) == 0
    (keys / "clients" / "x.key").write_text("not a key\n")
    with pytest.raises(ServeError, match=r"x.key' is not allowed: it must hold one CurveZMQ key"):
        curve_keys(str(keys))
    for f in (keys / "clients").iterdir():
        f.unlink()
    with pytest.raises(ServeError, match="holds no client's public key"):
        curve_keys(str(keys))
    assert make_keys(str(keys), "../evil") == 2 and make_keys(str(tmp_path / "none"), "a") == 2


def test_a_server_beyond_loopback_needs_keys():
    with pytest.raises(ServeError, match=r"serve.bind='tcp://0.0.0.0:5555' is not allowed without keys"):
        compose(["controller=pid", "serve.bind=tcp://0.0.0.0:5555"], "serve")
    with pytest.raises(ServeError, match="insecure"):  # no way round it
        compose(["controller=pid", "serve.bind=tcp://0.0.0.0:5555", "serve.insecure=true"], "serve")
    with pytest.raises(ServeError, match="task.judge=truth is not allowed with micropush.serve"):
        compose(["controller=pid", "task.judge=truth"], "serve")
    with pytest.raises(ServeError, match=r"serve.bind='udp://x' is not allowed: must be tcp://HOST:PORT"):
        compose(["controller=pid", "serve.bind=udp://x"], "serve")


def test_ipc_binds_only_a_new_socket_in_the_run_directory(tmp_path):
    """libzmq unlinks whatever is at the path it binds: an existing file, or one outside the run
    directory, is refused before anything is written; a bare name lands in the run directory."""
    victim = tmp_path / "precious.txt"
    victim.write_text("data")
    for bind in (f"ipc://{victim}", f"ipc://{tmp_path / 'elsewhere.sock'}", "ipc://../up.sock"):
        cfg, choices = compose(["controller=pid", f"serve.bind={bind}", f"serve.record={tmp_path / 'rec'}"], "serve")
        with pytest.raises(ServeError, match="is not allowed: .*(run directory|exists)"):
            serve(cfg, choices)
        assert victim.read_text() == "data" and not (tmp_path / "rec").exists()
    cfg, choices = compose(["controller=pid", "serve.bind=ipc://serve.sock", f"serve.record={tmp_path / 'rec'}"], "serve")
    ready, stop = [], threading.Event()
    thread = threading.Thread(target=serve, args=(cfg, choices, ready.append, stop), daemon=True)
    thread.start()
    try:
        deadline = time.monotonic() + 60
        while not ready and thread.is_alive() and time.monotonic() < deadline:
            time.sleep(0.02)
        assert ready and ready[0] == f"ipc://{tmp_path / 'rec' / 'serve.sock'}"
        s = req_socket(ready[0])
        assert ask(s, {"v": V, "type": "info"})["controller"] == "pid"
        s.close()
    finally:
        stop.set()
        thread.join(timeout=10)
    assert not thread.is_alive() and not (tmp_path / "rec" / "serve.sock").exists()


def test_one_client_owns_an_episode(tmp_path):
    """A second client can neither step nor reset the first's episode; the owner can, and an
    episode idle for serve.claim_after_s may be taken over."""
    robot, cell = spawn(2)
    with served(["controller=pid", "serve.claim_after_s=1.0"], tmp_path / "rec") as endpoint:
        a, b = req_socket(endpoint), req_socket(endpoint)
        tok = ask(a, {"v": V, "type": "reset", "seed": 2})["token"]
        step = {"v": V, "type": "step", "seq": 0, "t": 0.0, "robot": robot, "cell": cell}
        assert "error" not in ask(a, {**step, "token": tok})
        refused = ask(b, {"v": V, "type": "reset", "seed": 9})
        assert refused["code"] == "busy" and "in progress for another client" in refused["error"]
        assert ask(b, {**step, "seq": 1, "t": 1 / 60})["code"] == "no_token"
        stolen = ask(b, {**step, "seq": 1, "t": 1 / 60, "token": "0" * 24})
        assert stolen["code"] == "not_owner" and tok not in stolen["error"]
        reply = ask(a, {**step, "seq": 1, "t": 1 / 60, "token": tok})  # the owner's episode went on untouched
        assert "error" not in reply and reply["seq"] == 1
        tok2 = ask(a, {"v": V, "type": "reset", "seed": 4, "token": tok})["token"]  # the owner replaces its own
        assert tok2 != tok and ask(a, {"v": V, "type": "info"})["seed"] == 4
        time.sleep(1.2)  # the owner went away: after claim_after_s another client may take over
        tok3 = ask(b, {"v": V, "type": "reset", "seed": 5})["token"]
        assert ask(a, {**step, "token": tok2})["code"] == "not_owner"
        assert "error" not in ask(b, {**step, "token": tok3})
        a.close()
        b.close()


def test_a_step_far_ahead_is_refused_and_the_server_answers_on(tmp_path):
    """One step with t=1e7 would have the camera's filter predict 6e8 frames: refused at once."""
    robot, cell = spawn(0)
    with served(["controller=pid", "sensing=camera", "serve.max_skip=30"], tmp_path / "rec") as endpoint:
        s = req_socket(endpoint)
        tok = ask(s, {"v": V, "type": "reset", "seed": 0})["token"]
        step = {"v": V, "type": "step", "token": tok, "robot": robot, "cell": cell}
        assert "error" not in ask(s, {**step, "seq": 0, "t": 0.0})
        started = time.monotonic()
        far = ask(s, {**step, "seq": 1, "t": 1e7})
        assert "at most serve.max_skip=30" in far["error"] and time.monotonic() - started < 1.0
        assert "error" not in ask(s, {**step, "seq": 1, "t": 30 / 60})  # 30 frames: within the bound
        s.close()


def start_server(port: int, record: Path, *overrides) -> subprocess.Popen:
    p = subprocess.Popen([sys.executable, "-u", "-m", "micropush.serve", "controller=pid", *overrides,
                          f"serve.bind=tcp://127.0.0.1:{port}", f"serve.record={record}"],
                         cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    line = p.stdout.readline()  # it says where it serves once bound
    assert "micropush.serve:" in line, line + p.stdout.read()
    return p


def test_sigterm_closes_the_server_cleanly_and_the_recording_is_whole(tmp_path):
    port = free_port()
    p = start_server(port, tmp_path / "rec")
    try:
        s = req_socket(f"tcp://127.0.0.1:{port}")
        tok = ask(s, {"v": V, "type": "reset", "seed": 1})["token"]
        robot, cell = spawn(1)
        for k in range(50):
            assert "error" not in ask(s, {"v": V, "type": "step", "token": tok, "seq": k, "t": k / 60, "robot": robot,
                                          "cell": cell})
        s.close()
        p.send_signal(signal.SIGTERM)
        assert p.wait(timeout=10) == 0
    finally:
        if p.poll() is None:
            p.kill()
            p.wait()
    assert "stopped after 51 requests" in p.stdout.read()
    df, meta = recording.read(tmp_path / "rec" / "episode_0001.parquet")
    assert len(df) == 50 and meta["outcome"] is None and meta["seed"] == 1


def test_the_emulator_holds_zeroes_and_resumes_when_the_server_is_killed(tmp_path):
    """Real time at 60 fps: the server is killed mid-episode and started again; the emulator holds
    the last command, zeroes the field after rig.zero_after late frames, and resumes with a reset."""
    port = free_port()
    # still fluid: with the field zeroed the cell stays where it is, and the episode runs on
    setup = ("flow=none", "task.max_steps=900")
    server = start_server(port, tmp_path / "rec1", *setup)
    rig = subprocess.Popen([sys.executable, "-u", "-m", "micropush.rig", "controller=pid", "eval.episodes=1", *setup,
                            f"rig.server=tcp://127.0.0.1:{port}", f"rig.out={tmp_path / 'rig'}"],
                           cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    restarted = None
    try:
        line = rig.stdout.readline()
        assert "episode(s) against pid" in line, line
        time.sleep(2.0)  # two seconds of frames, then the server dies mid-episode
        server.kill()
        server.wait(timeout=10)
        restarted = start_server(port, tmp_path / "rec2", *setup)
        out, _ = rig.communicate(timeout=120)
        assert rig.returncode == 0, out
        restarted.send_signal(signal.SIGTERM)  # it writes the episode it served
        assert restarted.wait(timeout=10) == 0
    finally:
        for p in (server, restarted, rig):
            if p is not None and p.poll() is None:
                p.kill()
                p.wait()
    timing = pd.read_csv(tmp_path / "rig" / "rig.csv").iloc[0]
    assert timing.late > 6 and timing.zeroed > 0 and timing.resets >= 1, timing.to_dict()
    assert timing.frames == pd.read_csv(tmp_path / "rig" / "episodes.csv").steps.iloc[0]
    trace = pd.read_parquet(tmp_path / "rig" / "trace.parquet")
    assert (np.hypot(trace.sent_x, trace.sent_y) == 0).sum() >= timing.zeroed  # zeroed frames sent no field
    assert list((tmp_path / "rec2").glob("episode_*.parquet"))  # the restarted server served the rest


def test_an_emulator_refuses_a_server_of_another_curve(tmp_path):
    from micropush.rig.emulator import EmulatorError, emulate

    with served(["controller=pid", "curve=square"], tmp_path / "rec") as endpoint:
        cfg, choices = compose(["controller=pid", "rig.lockstep=true", f"rig.server={endpoint}",
                                f"rig.out={tmp_path / 'rig'}"], "rig")
        with pytest.raises(EmulatorError, match="is not allowed with this rig's"):
            emulate(cfg, choices)
    assert not (tmp_path / "rig").exists()


def test_serve_keys_refuses_a_used_directory(tmp_path):
    (tmp_path / "k").mkdir()
    (tmp_path / "k" / "x").write_text("")
    assert make_keys(str(tmp_path / "k")) == 2
    assert os.listdir(tmp_path / "k") == ["x"]


def test_the_emulator_runs_on_the_frame_clock_at_24_fps_with_a_camera(tmp_path):
    from micropush.rig.emulator import emulate

    overrides = ["controller=mpc", "sensing=camera", "sensing.frame_rate=24", "sensing.latency=2", "task.max_steps=120",
                 "eval.episodes=1"]  # 48 frames, two late, compensated on the server
    with served(overrides, tmp_path / "rec") as endpoint:
        cfg, choices = compose([*overrides, f"rig.server={endpoint}", f"rig.out={tmp_path / 'rig'}"], "rig")
        emulate(cfg, choices)
    timing = pd.read_csv(tmp_path / "rig" / "rig.csv").iloc[0]
    assert timing.frames == 48 and timing.outcome == "truncated" and timing.server_agrees
    assert timing.wall_s >= 47 / 24  # frames came on the 24 fps clock, not as fast as the replies
    # the server filtered the tracker's measurements (a camera rig sends centroids, not estimates)
    df, _ = recording.read(tmp_path / "rec" / "episode_0001.parquet")
    trace = pd.read_parquet(tmp_path / "rig" / "trace.parquet")
    assert len(df) == 49 and not np.allclose(df.robot_x.iloc[1:].to_numpy(), trace.seen_robot_x.to_numpy())


def test_two_servers_never_share_a_recording_directory(tmp_path):
    """Two servers started with one serve.record: the first claims it when it binds, the second
    is refused in one line and writes nothing there."""
    from micropush.rig.entry import ServeError, claim

    with served(["controller=pid"], tmp_path / "rec"):
        assert (tmp_path / "rec" / ".claimed").read_text().strip() == str(os.getpid())
        with pytest.raises(ServeError, match="another run writes into it"):
            claim(tmp_path / "rec", "serve.record")
        before = sorted(os.listdir(tmp_path / "rec"))
        cfg, choices = compose(["controller=pid", "serve.bind=tcp://127.0.0.1:*", f"serve.record={tmp_path / 'rec'}"], "serve")
        with pytest.raises(ServeError, match="serve.record=.* is not allowed"):
            serve(cfg, choices)
        assert sorted(os.listdir(tmp_path / "rec")) == before
