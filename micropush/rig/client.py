"""The rig's side of the wire: a connection to a served controller, and that controller as a
`micropush.control.base.Controller`, so that the rig emulator runs the in-process episode loop
with the controller in another process (docs/rig.md, Contract 2).

A DEALER socket with REQ's framing (an empty delimiter frame): a late reply does not block the next
frame's request, and replies are matched to requests by `seq`. Units: px, s, px/s.
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np

from micropush.control.base import Controller
from micropush.rig import protocol


class ServerError(RuntimeError):
    """The server answered with an error, or did not answer in time (lockstep); one line."""


class Connection:
    """One DEALER socket to `address`; `keys`: a directory with server.key and client.key(_secret)."""

    def __init__(self, address: str, keys: str | None = None):
        import zmq

        self.zmq = zmq
        self.ctx = zmq.Context.instance()
        self.sock = self.ctx.socket(zmq.DEALER)
        self.sock.setsockopt(zmq.LINGER, 0)
        self.sock.setsockopt(zmq.IMMEDIATE, 1)  # no queueing for a server that is not there: a frame is late instead
        self.sock.setsockopt(zmq.RECONNECT_IVL, 100)
        if keys is not None:
            d = Path(keys)
            self.sock.curve_serverkey = (d / "server.key").read_bytes().strip()
            self.sock.curve_publickey = (d / "client.key").read_bytes().strip()
            self.sock.curve_secretkey = (d / "client.key_secret").read_bytes().strip()
        self.sock.connect(address)
        self.address = address

    def send(self, msg: dict) -> bool:
        """Send without waiting; False where no server is connected to take it."""
        try:
            self.sock.send_multipart([b"", protocol.encode(msg)], flags=self.zmq.NOBLOCK)
            return True
        except self.zmq.Again:
            return False

    def recv(self, until: float) -> dict | None:
        """The next reply before the monotonic time `until`, or None."""
        while True:
            left = until - time.monotonic()
            if left <= 0 or not self.sock.poll(max(1, int(left * 1e3))):
                if time.monotonic() >= until:
                    return None
                continue
            frames = self.sock.recv_multipart()
            msg, _ = protocol.decode(frames[-1], max_bytes=1 << 24)
            return msg

    def request(self, msg: dict, timeout_s: float) -> dict:
        """Send and wait for the reply (matched by `seq` where the request has one)."""
        until = time.monotonic() + timeout_s
        while not self.send(msg):
            if time.monotonic() > until:
                raise ServerError(f"no server at {self.address} took the {msg['type']} request within {timeout_s:g} s")
            time.sleep(0.01)
        while True:
            reply = self.recv(until)
            if reply is None:
                raise ServerError(f"the server at {self.address} did not answer the {msg['type']} request within "
                                  f"{timeout_s:g} s")
            if reply.get("seq") is not None and reply["seq"] != msg.get("seq"):
                continue  # a late reply to an earlier frame
            if "error" in reply and not ("seq" in msg and reply.get("code") == "no_episode"):
                raise ServerError(f"the server refused the {msg['type']} request: {reply['error']}")
            return reply

    def close(self) -> None:
        self.sock.close()


def step_message(seq: int, obs, measured: dict | None = None, token: str | None = None) -> dict:
    """What a rig sends for one frame: the seen positions (px), time (s), detections, flow (px/s),
    and the episode's token (the reset reply's). `measured`: a camera tracker's own measurements
    ({name: (x, y) or None}), sent instead of the filtered estimate, as a rig's tracker sends its
    centroids (the server filters them)."""
    if measured is None:
        robot, cell = [float(obs.p_r[0]), float(obs.p_r[1])], [float(obs.p_c[0]), float(obs.p_c[1])]
        robot_ok, cell_ok = bool(obs.robot_ok), bool(obs.cell_ok)
    else:
        robot, cell = ([float(v) for v in measured[k]] if measured[k] is not None else None for k in ("robot", "cell"))
        robot_ok, cell_ok = robot is not None, cell is not None
    msg = {"v": protocol.VERSION, "type": "step", "token": token, "seq": seq, "t": float(obs.t), "robot": robot,
           "cell": cell, "robot_ok": robot_ok, "cell_ok": cell_ok}
    if np.isfinite(obs.flow_speed):
        msg["flow_speed"] = float(obs.flow_speed)
    return msg


class RemoteController(Controller):
    """A served controller, called once a frame.

    Args:
        conn: the connection.
        measured: () -> a camera tracker's measurements to send (`step_message`), or None.
        deadline_s: None (lockstep): wait for every reply (up to `timeout_s`, then ServerError);
            else a reply later than this after the request is late: the last command is held,
            and after `zero_after` late frames in a row the field is zeroed.
        timeout_s: lockstep's wait, and the reset's.
        zero_after: see deadline_s.
    """

    def __init__(self, conn: Connection, deadline_s: float | None, timeout_s: float, zero_after: int, measured=None):
        super().__init__()
        self.conn, self.deadline_s, self.timeout_s, self.zero_after = conn, deadline_s, float(timeout_s), int(zero_after)
        self.measured = measured  # () -> a camera tracker's measurements, or None: send the seen state
        self.seed = 0
        self.token: str | None = None  # the episode's, from its reset reply; sent with every step and reset
        self.stats: dict = {}

    def start(self, seed: int) -> RemoteController:
        """Set the seed the next episode's reset sends (`rollout.Episode` calls `reset(rng)`)."""
        self.seed = int(seed)
        return self

    def reset(self, rng: np.random.Generator) -> None:
        reply = self.conn.request({"v": protocol.VERSION, "type": "reset", "seed": self.seed, "token": self.token},
                                  self.timeout_s)
        self.token = reply["token"]
        self.seq = -1
        self.held = np.zeros(2)
        self.late_run = 0
        self.counts = {"frames": 0, "late": 0, "zeroed": 0, "resets": 0, "errors": 0}
        self.rtt: list[float] = []
        self.server_outcome = None
        self.stats = {}
        self.nominal, self.action, self.phase = np.zeros(2), np.zeros(2), ""

    def act(self, obs) -> np.ndarray:
        self.seq += 1
        self.counts["frames"] += 1
        msg = step_message(self.seq, obs, self.measured() if self.measured is not None else None, self.token)
        sent = time.monotonic()
        if self.deadline_s is None:
            reply = self.conn.request(msg, self.timeout_s)
            if "error" in reply:
                raise ServerError(f"the server refused step {self.seq}: {reply['error']}")
        else:
            reply = self._within_deadline(msg, sent, obs)
        if reply is None:  # late: hold, then zero
            self.counts["late"] += 1
            self.late_run += 1
            if self.late_run >= self.zero_after:
                self.counts["zeroed"] += 1
                self.held = np.zeros(2)
            return self.held.copy()
        self.rtt.append(time.monotonic() - sent)
        self.late_run = 0
        self._take(reply)
        return self.held.copy()

    def _take(self, reply: dict) -> None:
        self.held = np.array(reply["u"], dtype=float)
        self.nominal = np.array(reply.get("u_nominal", reply["u"]), dtype=float)
        self.action = np.array(reply.get("action", (0.0, 0.0)), dtype=float)
        self.phase = str(reply.get("phase", ""))
        if reply.get("done"):
            self.server_outcome = reply.get("outcome")
            self.stats = dict(reply.get("episode") or {})

    def _within_deadline(self, msg: dict, sent: float, obs) -> dict | None:
        until = sent + self.deadline_s
        if not self.conn.send(msg):
            return None
        while True:
            reply = self.conn.recv(until)
            if reply is None:
                return None
            if reply.get("code") == "no_episode":  # a restarted server: resume where the rig is
                self.counts["errors"] += 1
                self.counts["resets"] += 1
                self.conn.send({"v": protocol.VERSION, "type": "reset", "seed": self.seed, "waypoint": int(obs.index),
                                "token": self.token})
                return None
            if reply.get("ok") and "token" in reply:  # a reset's reply (a restarted server's new episode)
                self.token = reply["token"]
                continue
            if "error" in reply:
                if reply.get("seq", msg["seq"]) == msg["seq"]:
                    self.counts["errors"] += 1
                    return None
                continue
            if reply.get("seq") == msg["seq"]:
                return reply
            # a late reply to an earlier frame, or a reset's: skipped

    def finish(self, obs) -> None:
        """Send the episode's last frame, for the server to judge and record it; keeps its outcome
        and counters (`episode_stats`)."""
        self.seq += 1
        try:
            reply = self.conn.request(step_message(self.seq, obs, self.measured() if self.measured else None,
                                                   self.token), self.timeout_s)
        except ServerError:
            return
        if "error" not in reply:
            self._take(reply)

    def episode_stats(self) -> dict:
        return self.stats
