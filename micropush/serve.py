"""Serve a controller to a rig over ZeroMQ (docs/rig.md, Contract 2).

    python -m micropush.serve controller=mpc curve=clover [serve.bind=tcp://127.0.0.1:5555]
        [serve.budget_ms=10] [serve.record=DIR] [any run override: sensing=..., task.*, simulator.*]
    python -m micropush.serve keys DIR [--client NAME]   # CurveZMQ keys, and the clients allowed

The server holds the task (curve, waypoint progression, termination, judged on the positions it
is sent: task.judge=seen) and the controller of the composed run config, answers `reset`, `step`
and `info` requests (msgpack maps, JSON accepted) on a REP socket, and records every served
episode (`serve.record`, one recording per episode with its timings). It binds 127.0.0.1 unless
told otherwise; another address needs `serve.keys=DIR`, and then only the clients whose public
keys are in DIR/clients/ are answered (CurveZMQ with a ZAP authenticator). `ipc://NAME` binds a
socket file inside the run directory, never over an existing path. The client that resets an
episode owns it (its token). A malformed request gets a one-line error reply and the server goes
on; SIGTERM or Ctrl-C stops it within a second, whatever a request is doing: the episode in
progress is written and it exits 0.
"""

from __future__ import annotations

import os
import signal
import sys
import traceback
from pathlib import Path

from omegaconf import DictConfig, OmegaConf

from micropush.config import one_line
from micropush.rig import protocol
from micropush.rig.entry import ServeError, claim, compose, fresh_dir, run_config

POLL_MS = 100  # how often the loop looks up from the socket for a signal


class Stopped(BaseException):
    """SIGTERM or SIGINT during a request: not an Exception, so no handler of a request takes it."""


def info_fields(cfg: DictConfig, choices: dict, dt: float, budget_s: float | None) -> dict:
    return {"protocol": protocol.VERSION, "controller": choices.get("controller"), "curve": choices.get("curve"),
            "sensing": choices.get("sensing"), "simulator": choices.get("simulator"), "dt": dt,
            "budget_ms": None if budget_s is None else budget_s * 1e3,
            "choices": {k: v for k, v in choices.items() if "/" not in k or k == "controller/nominal"},
            "config": OmegaConf.to_container(run_config(cfg, "serve"), resolve=True)}


def build(cfg: DictConfig, choices: dict, log_dir: Path | None):
    """The served task, controller and log of a checked config."""
    from micropush.build import build_controller, build_observer, build_predictor, build_task, control_step
    from micropush.rig.recording import sidecar_meta
    from micropush.rig.served import Served, ServedLog, WirePlant
    from micropush.sim.actuation import Actuator

    run = run_config(cfg, "serve")
    try:
        sim_task = build_task(run)  # the task's curve and checks, as a run builds them
        controller = build_controller(run)
    except (FileNotFoundError, ValueError) as e:
        raise ServeError(str(e).strip('"')) from None
    plant = sim_task.plant
    sim = run.simulator
    sensing = run.get("sensing") or {}
    kalman, capture_lag = None, 0
    predictor = build_predictor(run)  # the in-process plant's, on the commands this server sends
    if sensing.get("microscope") is not None:  # the camera's filter, on the positions a rig's tracker sends
        # with a predictor the filter's estimate stays at capture and the predictor carries it
        capture_lag = int(sensing.latency) if predictor is not None else 0
        kalman = (float(sensing.accel_sigma), float(sensing.meas_sigma), int(sensing.latency) - capture_lag)
    actuator = Actuator(float(sim.v_max), float(sim.envelope_eps), float(sim.k_f), int(sim.latency_steps),
                        sim.get("speed_map"))
    wire = WirePlant(plant.dt, plant.robot_radius, plant.cell_radius, actuator,
                     tau=float(sim.velocity_filter_tau), kalman=kalman, predictor=predictor, capture_lag=capture_lag,
                     observer=build_observer(run))
    from hydra.utils import instantiate

    step = control_step(run)
    task_kwargs = {"max_steps": step["max_steps"]} if "max_steps" in step else {}
    task = instantiate(run.task, simulator=wire, waypoints=sim_task.base_waypoints, closed=sim_task.closed, **task_kwargs)
    budget_ms = cfg.serve.budget_ms
    budget_s = float(budget_ms) / 1e3 if budget_ms is not None else plant.dt
    served = Served(task, controller, info_fields(cfg, choices, plant.dt, budget_s), budget_s,
                    max_skip=int(cfg.serve.max_skip), claim_after_s=float(cfg.serve.claim_after_s))
    if log_dir is not None:
        meta = sidecar_meta(run, {"kind": "micropush.serve", "choices": served.info["choices"]})
        served.log = ServedLog(log_dir, meta, served)
    return served


def respond(served, data: list[bytes], max_bytes: int) -> bytes:
    """One request's frames -> the reply's bytes; never raises for what a client sent."""
    fmt = protocol.MSGPACK
    try:
        if len(data) != 1:
            raise protocol.ProtocolError(f"a message of {len(data)} frames is not allowed: one frame per message")
        msg, fmt = protocol.decode(data[0], max_bytes)
        reply = served.handle(protocol.parse(msg))
    except protocol.ProtocolError as e:
        reply = protocol.error(str(e), e.code)
    except Exception as e:  # noqa: BLE001 - a controller's failure is this request's error, not the server's end
        traceback.print_exc(file=sys.stderr)
        reply = protocol.error(f"the server failed on this request: {type(e).__name__}: {one_line(e)}", "internal")
    return protocol.encode(reply, fmt)


def _z85_key(path: Path, key: str) -> bytes:
    """One CurveZMQ key (40 Z85 characters) from a file; ServeError naming the file otherwise."""
    from zmq.utils import z85

    try:
        text = path.read_bytes()[:4096].strip()
        if len(text) != 40 or len(z85.decode(text)) != 32:
            raise ValueError
    except (OSError, ValueError, KeyError):
        raise ServeError(f"{key}: {str(path)!r} is not allowed: it must hold one CurveZMQ key, 40 Z85 characters "
                         "(python -m micropush.serve keys DIR writes them)") from None
    return text


def curve_keys(directory: str) -> tuple[bytes, bytes, frozenset[bytes]]:
    """The server's (public, secret) CurveZMQ keys from DIR/server.key and DIR/server.key_secret,
    and the allow-list: the public key of every client in DIR/clients/*.key."""
    d = Path(directory)
    if not (d / "server.key").is_file() or not (d / "server.key_secret").is_file():
        raise ServeError(f"serve.keys={directory!r} is not allowed: it holds no server.key and server.key_secret "
                         "(python -m micropush.serve keys DIR makes them)")
    clients = sorted((d / "clients").glob("*.key")) if (d / "clients").is_dir() else []
    if not clients:
        raise ServeError(f"serve.keys={directory!r} is not allowed: {str(d / 'clients')!r} holds no client's public "
                         "key (NAME.key), so no client could be answered (python -m micropush.serve keys DIR "
                         "--client NAME adds one)")
    allowed = frozenset(_z85_key(p, "serve.keys") for p in clients)
    return _z85_key(d / "server.key", "serve.keys"), _z85_key(d / "server.key_secret", "serve.keys"), allowed


class AllowList:
    """The ZAP credentials provider: a client is answered only if its public key is listed."""

    def __init__(self, keys: frozenset[bytes]):
        self.keys = keys

    def callback(self, domain: str, key: bytes) -> bool:
        return key in self.keys


def _write_secret(path: Path, data: bytes) -> None:
    fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o600)
    with os.fdopen(fd, "wb") as f:
        f.write(data + b"\n")


def make_keys(directory: str, client: str | None = None) -> int:
    """Write a server and a client CurveZMQ key pair into DIR, the client's public key into the
    allow-list DIR/clients/ (secrets readable by the owner only); with `client`, add one more
    client pair NAME.key(_secret) to an existing DIR."""
    import zmq

    d = Path(directory)
    if client is not None:
        if not client.isidentifier() or client in ("server", "client"):
            print(f"micropush: error: --client {client!r} is not allowed: a name of letters, digits and _ "
                  "(not server or client)", file=sys.stderr)
            return 2
        if not (d / "server.key").is_file():
            print(f"micropush: error: keys {str(d)!r} is not allowed with --client: it holds no server.key "
                  "(python -m micropush.serve keys DIR first)", file=sys.stderr)
            return 2
        if (d / "clients" / f"{client}.key").exists() or (d / f"{client}.key").exists():
            print(f"micropush: error: --client {client!r} is not allowed: {client}.key exists in {str(d)!r}",
                  file=sys.stderr)
            return 2
        names = [client]
    else:
        if d.exists() and any(d.iterdir()):
            print(f"micropush: error: keys {str(d)!r} is not allowed: it exists and is not empty", file=sys.stderr)
            return 2
        d.mkdir(parents=True, exist_ok=True)
        names = ["server", "client"]
    (d / "clients").mkdir(exist_ok=True)
    for who in names:
        public, secret = zmq.curve_keypair()
        (d / f"{who}.key").write_bytes(public + b"\n")
        _write_secret(d / f"{who}.key_secret", secret)
        if who != "server":
            (d / "clients" / f"{who}.key").write_bytes(public + b"\n")
    if client is not None:
        print(f"wrote {d}/{client}.key, {client}.key_secret and {d}/clients/{client}.key (the allow-list; a server "
              "reads it when it starts)")
    else:
        print(f"wrote {d}/server.key, server.key_secret (the server's: serve.keys={d}), client.key, client.key_secret "
              f"(give the client server.key and its own pair) and clients/client.key (the server's allow-list)")
    return 0


def ipc_path(bind: str, out: Path) -> Path | None:
    """The socket file of an `ipc://` bind: a bare NAME is placed in the run directory `out`; a
    path must lie inside `out` and not exist (libzmq unlinks whatever is at an ipc path it binds)."""
    if not bind.startswith("ipc://"):
        return None
    text = bind[len("ipc://"):]
    path = (out / text) if "/" not in text else Path(text)
    resolved = path.resolve()
    if not resolved.is_relative_to(out.resolve()):
        raise ServeError(f"serve.bind={bind!r} is not allowed: an ipc socket lies in the run directory "
                         f"({str(out)!r}; serve.bind=ipc://NAME puts it there)")
    if os.path.lexists(path):
        raise ServeError(f"serve.bind={bind!r} is not allowed: {str(path)!r} exists (a bind would delete it)")
    return path


def _socket(ctx, max_bytes: int, keys):
    """The server's REP socket (and its ZAP authenticator where it has keys, else None)."""
    import zmq

    sock = ctx.socket(zmq.REP)
    sock.setsockopt(zmq.LINGER, 0)
    # far beyond max_bytes libzmq drops the peer without reading (no error reply can go back)
    sock.setsockopt(zmq.MAXMSGSIZE, max(1 << 20, 16 * max_bytes))
    auth = None
    if keys is not None:
        from zmq.auth.thread import ThreadAuthenticator

        # ZAP: CurveZMQ alone encrypts for anyone who knows the server's public key; the
        # authenticator answers only the clients of the allow-list
        auth = ThreadAuthenticator(ctx)
        auth.start()
        auth.configure_curve_callback(domain="*", credentials_provider=AllowList(keys[2]))
        sock.curve_server = True
        sock.curve_publickey, sock.curve_secretkey = keys[0], keys[1]
    return sock, auth


def _close(sock, auth, ctx) -> None:
    sock.close()
    if auth is not None:
        auth.stop()
    ctx.term()


def _answer(sock, served, max_bytes: int, stopping, busy: list) -> int:
    """Answer requests until `stopping()` (or a signal abandons one: Stopped); the number answered.
    `busy[0]` is True while a request is computed (the signal handler reads it)."""
    requests = 0
    while not stopping():
        if not sock.poll(POLL_MS):
            continue
        frames = sock.recv_multipart()
        busy[0] = True
        try:
            reply = respond(served, frames, max_bytes)
        except Stopped:
            break
        finally:
            busy[0] = False
        sock.send(reply)
        requests += 1
        if served.log is not None and served.log.ended:
            served.log.write_ended()  # in the background: no request waits for a file
    return requests


def serve(cfg: DictConfig, choices: dict, ready=None, stop_event=None) -> int:
    """Bind, answer until SIGTERM or Ctrl-C (or `stop_event`, for a server in a thread), write the
    episode in progress; returns the exit code. `ready(endpoint)` is called once bound."""
    import gc
    import threading

    import zmq

    out = fresh_dir("serve.record", cfg.serve.record, "runs/serve")
    bind = str(cfg.serve.bind)
    sock_file = ipc_path(bind, out)
    keys = curve_keys(cfg.serve["keys"]) if cfg.serve["keys"] is not None else None
    served = build(cfg, choices, out)
    # what is built lives as long as the server: out of the collector's reach, a full collection
    # no longer walks the controller's (torch's, cvxpy's) objects in the middle of a request
    gc.collect()
    gc.freeze()
    ctx = zmq.Context()
    max_bytes = int(cfg.serve.max_bytes)
    sock, auth = _socket(ctx, max_bytes, keys)
    made_dir = False
    try:
        if sock_file is not None:
            made_dir = not out.exists()
            out.mkdir(parents=True, exist_ok=True)
            bind = f"ipc://{sock_file}"
        sock.bind(bind)
    except zmq.ZMQError as e:
        _close(sock, auth, ctx)
        if made_dir:
            out.rmdir()  # a refused run writes nothing
        raise ServeError(f"serve.bind={cfg.serve.bind!r} is not allowed: {e}") from None
    try:  # bound: the recording directory is this server's from now on
        claim(out, "serve.record")
    except ServeError:
        _close(sock, auth, ctx)
        if sock_file is not None:
            sock_file.unlink(missing_ok=True)
        if made_dir and not any(out.iterdir()):
            out.rmdir()
        raise
    stop = []
    busy = [False]

    def on_signal(signum, frame):
        stop.append(signum)
        if busy[0]:  # a request in progress is abandoned: the server stops within a second whatever it does
            raise Stopped(signum)

    in_main = threading.current_thread() is threading.main_thread()
    previous = {s: signal.signal(s, on_signal) for s in (signal.SIGTERM, signal.SIGINT)} if in_main else {}
    endpoint = sock.getsockopt(zmq.LAST_ENDPOINT).decode()
    info = served.info
    print(f"micropush.serve: controller={info['controller']} curve={info['curve']} sensing={info['sensing']} "
          f"on {endpoint} (protocol {protocol.VERSION}, {1.0 / info['dt']:g} fps, budget {info['budget_ms']:.3g} ms"
          f"{f', CurveZMQ, {len(keys[2])} client key(s) allowed' if keys else ''}); recording into {out}", flush=True)
    if ready is not None:
        ready(endpoint)
    requests = 0
    try:
        requests = _answer(sock, served, max_bytes, lambda: bool(stop) or (stop_event is not None and stop_event.is_set()),
                           busy)
    finally:
        busy[0] = False
        if served.log is not None:
            served.log.close()
        _close(sock, auth, ctx)
        if sock_file is not None and os.path.lexists(sock_file):
            os.unlink(sock_file)
        for s, h in previous.items():
            signal.signal(s, h)
    written = len(served.log.written) if served.log is not None else 0
    print(f"micropush.serve: stopped after {requests} requests, {served.episode} episodes; wrote {written} "
          f"recording(s) into {out}", flush=True)
    return 0


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    if argv[:1] == ["keys"]:
        if len(argv) == 2:
            return make_keys(argv[1])
        if len(argv) == 4 and argv[2] == "--client":
            return make_keys(argv[1], argv[3])
        print("usage: python -m micropush.serve keys DIR [--client NAME]", file=sys.stderr)
        return 2
    if any(a in ("-h", "--help") for a in argv):
        print(__doc__)
        return 0
    try:
        cfg, choices = compose(argv, "serve")
        return serve(cfg, choices)
    except ServeError as e:
        print(f"micropush: error: {e}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
