"""Serve a controller to a rig over ZeroMQ (docs/rig.md, Contract 2).

    python -m micropush.serve controller=mpc curve=clover [serve.bind=tcp://127.0.0.1:5555]
        [serve.budget_ms=10] [serve.record=DIR] [any run override: sensing=..., task.*, simulator.*]
    python -m micropush.serve keys DIR     # CurveZMQ keys for a server beyond loopback

The server holds the task (curve, waypoint progression, termination, judged on the positions it
is sent: task.judge=seen) and the controller of the composed run config, answers `reset`, `step`
and `info` requests (msgpack maps, JSON accepted) on a REP socket, and records every served
episode (`serve.record`, one recording per episode with its timings). It binds 127.0.0.1 unless
told otherwise; another address needs `serve.keys=DIR` or `serve.insecure=true`. A malformed
request gets a one-line error reply and the server goes on; SIGTERM or Ctrl-C writes the episode
in progress and exits 0.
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
from micropush.rig.entry import ServeError, compose, fresh_dir, run_config

POLL_MS = 100  # how often the loop looks up from the socket for a signal


def info_fields(cfg: DictConfig, choices: dict, dt: float, budget_s: float | None) -> dict:
    return {"protocol": protocol.VERSION, "controller": choices.get("controller"), "curve": choices.get("curve"),
            "sensing": choices.get("sensing"), "simulator": choices.get("simulator"), "dt": dt,
            "budget_ms": None if budget_s is None else budget_s * 1e3,
            "choices": {k: v for k, v in choices.items() if "/" not in k or k == "controller/nominal"},
            "config": OmegaConf.to_container(run_config(cfg, "serve"), resolve=True)}


def build(cfg: DictConfig, choices: dict, log_dir: Path | None):
    """The served task, controller and log of a checked config."""
    from micropush.build import build_controller, build_task, control_step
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
    kalman = None
    if sensing.get("microscope") is not None:  # the camera's filter, on the positions a rig's tracker sends
        kalman = (float(sensing.accel_sigma), float(sensing.meas_sigma), int(sensing.latency))
    actuator = Actuator(float(sim.v_max), float(sim.envelope_eps), float(sim.k_f), int(sim.latency_steps))
    wire = WirePlant(plant.dt, plant.robot_radius, plant.cell_radius, actuator,
                     tau=float(sim.velocity_filter_tau), kalman=kalman)
    from hydra.utils import instantiate

    step = control_step(run)
    task_kwargs = {"max_steps": step["max_steps"]} if "max_steps" in step else {}
    task = instantiate(run.task, simulator=wire, waypoints=sim_task.base_waypoints, closed=sim_task.closed, **task_kwargs)
    budget_ms = cfg.serve.budget_ms
    budget_s = float(budget_ms) / 1e3 if budget_ms is not None else plant.dt
    served = Served(task, controller, info_fields(cfg, choices, plant.dt, budget_s), budget_s)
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


def curve_keys(directory: str) -> tuple[bytes, bytes]:
    """The server's (public, secret) CurveZMQ keys from DIR/server.key and DIR/server.key_secret."""
    d = Path(directory)
    try:
        return (d / "server.key").read_bytes().strip(), (d / "server.key_secret").read_bytes().strip()
    except OSError:
        raise ServeError(f"serve.keys={directory!r} is not allowed: it holds no server.key and server.key_secret "
                         "(python -m micropush.serve keys DIR makes them)") from None


def make_keys(directory: str) -> int:
    """Write a server and a client CurveZMQ key pair into DIR (secrets readable by the owner only)."""
    import zmq

    d = Path(directory)
    if d.exists() and any(d.iterdir()):
        print(f"micropush: error: keys {str(d)!r} is not allowed: it exists and is not empty", file=sys.stderr)
        return 2
    d.mkdir(parents=True, exist_ok=True)
    for who in ("server", "client"):
        public, secret = zmq.curve_keypair()
        (d / f"{who}.key").write_bytes(public + b"\n")
        path = d / f"{who}.key_secret"
        fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o600)
        with os.fdopen(fd, "wb") as f:
            f.write(secret + b"\n")
    print(f"wrote {d}/server.key, server.key_secret (the server's: serve.keys={d}), client.key, client.key_secret "
          f"(give the client server.key and its own pair)")
    return 0


def serve(cfg: DictConfig, choices: dict, ready=None, stop_event=None) -> int:
    """Bind, answer until SIGTERM or Ctrl-C (or `stop_event`, for a server in a thread), write the
    episode in progress; returns the exit code. `ready(endpoint)` is called once bound."""
    import gc
    import threading

    import zmq

    out = fresh_dir("serve.record", cfg.serve.record, "runs/serve")
    served = build(cfg, choices, out)
    # what is built lives as long as the server: out of the collector's reach, a full collection
    # no longer walks the controller's (torch's, cvxpy's) objects in the middle of a request
    gc.collect()
    gc.freeze()
    ctx = zmq.Context()
    sock = ctx.socket(zmq.REP)
    sock.setsockopt(zmq.LINGER, 0)
    max_bytes = int(cfg.serve.max_bytes)
    # far beyond max_bytes libzmq drops the peer without reading (no error reply can go back)
    sock.setsockopt(zmq.MAXMSGSIZE, max(1 << 20, 16 * max_bytes))
    if cfg.serve["keys"] is not None:
        public, secret = curve_keys(cfg.serve["keys"])
        sock.curve_server = True
        sock.curve_publickey, sock.curve_secretkey = public, secret
    try:
        sock.bind(cfg.serve.bind)
    except zmq.ZMQError as e:
        sock.close()
        ctx.term()
        raise ServeError(f"serve.bind={cfg.serve.bind!r} is not allowed: {e}") from None
    stop = []

    def on_signal(signum, frame):
        stop.append(signum)

    in_main = threading.current_thread() is threading.main_thread()
    previous = {s: signal.signal(s, on_signal) for s in (signal.SIGTERM, signal.SIGINT)} if in_main else {}
    endpoint = sock.getsockopt(zmq.LAST_ENDPOINT).decode()
    info = served.info
    print(f"micropush.serve: controller={info['controller']} curve={info['curve']} sensing={info['sensing']} "
          f"on {endpoint} (protocol {protocol.VERSION}, {1.0 / info['dt']:g} fps, budget {info['budget_ms']:.3g} ms"
          f"{', CurveZMQ' if cfg.serve['keys'] else ''}); recording into {out}", flush=True)
    if ready is not None:
        ready(endpoint)
    requests = 0
    try:
        while not stop and not (stop_event is not None and stop_event.is_set()):
            if not sock.poll(POLL_MS):
                continue
            frames = sock.recv_multipart()
            sock.send(respond(served, frames, max_bytes))
            requests += 1
            if served.log is not None and served.log.ended:
                served.log.write_ended()  # in the background: no request waits for a file
    finally:
        if served.log is not None:
            served.log.close()
        sock.close()
        ctx.term()
        for s, h in previous.items():
            signal.signal(s, h)
    written = len(served.log.written) if served.log is not None else 0
    print(f"micropush.serve: stopped after {requests} requests, {served.episode} episodes; wrote {written} "
          f"recording(s) into {out}", flush=True)
    return 0


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    if argv[:1] == ["keys"]:
        if len(argv) != 2:
            print("usage: python -m micropush.serve keys DIR", file=sys.stderr)
            return 2
        return make_keys(argv[1])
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
