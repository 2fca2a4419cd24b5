"""A served task and controller, stepped by a rig's messages (docs/rig.md, Contract 2); no sockets.

On a rig only the tracked positions exist, so the served task is the in-process one
(`PushingTask(judge="seen")`) over `WirePlant`, a plant whose measurements arrive in messages:
the estimator (the velocity filter, or the camera's Kalman filter) runs here on what is received,
the command goes through the one `Actuator` (the shared envelope), and the waypoints advance and
the episode ends on the seen cell. Given the same positions, a served episode is the in-process
`task.judge=seen` run, float for float (tests/test_serve.py).

Step k's message carries what was seen at frame k: it completes the task step of the command
sent at frame k - 1 (progress and termination judged on it), then the controller acts on it.
Units: px, s, px/s, rad, Hz.
"""

from __future__ import annotations

import math
import secrets
import time

import numpy as np

from micropush.control.base import Controller
from micropush.plant import Observation
from micropush.rig.protocol import VERSION, ProtocolError
from micropush.seeding import episode_rngs
from micropush.sensing.estimator import ConstantVelocityKalman, VelocityFilter
from micropush.sensing.state import Seen
from micropush.sim.actuation import Actuator, field_command
from micropush.task.pushing import PushingTask


class WirePlant:
    """A `micropush.plant.Plant` whose measurements come from a rig: `receive` the next one, then
    `step` consumes it. It knows no truth (`truth()` is None).

    Args:
        dt: the frame interval (s). robot_radius, cell_radius: px.
        actuator: the envelope, the latency (to report the heading the rig applies) and k_f.
        tau: the velocity filter's time constant (s), or None to use the Kalman filter:
        kalman: (accel_sigma px/s^2, meas_sigma px, frames ahead) of the camera's filter.
        predictor: the delay predictor (`micropush.sensing.predictor`), the in-process plant's
            own: the estimate carried `capture_lag` frames (the camera's latency, where the
            Kalman filter does not predict across it) plus the actuator's latency, over the
            commands this server sent; None: the estimate as it is.
        capture_lag: frames between the estimate and the frame's arrival (the camera's latency
            with a predictor, else 0).
        observer: the drift observer (`micropush.sensing.observer`) on the estimate and the
            commands applied, as in the simulator; None: no `flow_estimate`. A message that skips
            frames restarts its difference (the skipped frames are not seen).
    """

    def __init__(self, dt: float, robot_radius: float, cell_radius: float, actuator: Actuator,
                 tau: float | None = 0.1, kalman: tuple[float, float, int] | None = None,
                 predictor=None, capture_lag: int = 0, observer=None):
        self.dt, self.robot_radius, self.cell_radius = float(dt), float(robot_radius), float(cell_radius)
        self.actuator, self.tau, self.kalman = actuator, tau, kalman
        self.predictor, self.capture_lag, self.observer = predictor, int(capture_lag), observer
        self.t, self.steps = 0.0, 0
        self._next: dict | None = None
        self._seen: Observation | None = None

    @property
    def u_applied(self) -> np.ndarray:
        return self.actuator.u_applied

    @property
    def u_sent(self) -> np.ndarray:
        return self.actuator.u_sent

    def reset(self, robot, cell, rng, heading: float = 0.0) -> Observation:
        """A new episode; `robot`, `cell` (px) stand in until the first measurement arrives."""
        self.actuator.reset(heading)
        self.sent_heading, self.sent_frequency = float(heading), 0.0
        self.t, self.steps, self._t_last = 0.0, 0, None
        if self.predictor is not None:
            self.predictor.reset(self.capture_lag + self.actuator.latency_steps * self.predictor.actuator, self.dt)
        if self.observer is not None:
            self.observer.reset(self.dt, self.capture_lag)
        p = [float(robot[0]), float(robot[1]), float(cell[0]), float(cell[1])]
        self._start(p)
        self._seen = self._view(p, self._velocities(), True, True, math.nan)
        return self._seen

    def _start(self, p: list[float]) -> None:
        if self.kalman is None:
            self.filter = VelocityFilter(self.tau, self.dt)
            self.filter.reset(p)
        else:
            accel, meas, _ = self.kalman
            self.kf = [ConstantVelocityKalman(self.dt, accel, meas) for _ in range(2)]
            self.kf[0].reset(p[:2])
            self.kf[1].reset(p[2:])

    def _velocities(self) -> list[float]:
        if self.kalman is None:
            return list(self.filter.v)
        return [*self.kf[0].x[2:], *self.kf[1].x[2:]]

    def _observe(self, p, first: bool) -> None:
        if self.observer is not None:
            self.observer.update(p[:2], p[2:], self.actuator.u_applied, first)

    def _view(self, p, v, robot_ok, cell_ok, flow_speed) -> Observation:
        estimate = self.observer.flow_speed if self.observer is not None else math.nan
        if self.predictor is not None:  # carried to when the next command acts
            seen = self.predictor.predict(Seen((p[0], p[1]), (p[2], p[3]), v[:2], v[2:]),
                                          None if math.isnan(flow_speed) else flow_speed)
            p, v = [*seen.p_r, *seen.p_c], [*seen.v_r, *seen.v_c]
        return Observation(t=self.t, p_r=np.array(p[:2]), p_c=np.array(p[2:]), v_r=np.array(v[:2]),
                           v_c=np.array(v[2:]), heading=self.actuator.heading, flow_speed=flow_speed,
                           robot_ok=robot_ok, cell_ok=cell_ok, flow_estimate=estimate)

    def first(self, m: dict) -> None:
        """The episode's first measurement: the estimator starts on it, zero velocities."""
        self.t, self._t_last = m["t"], m["t"]
        p = self._positions(m, None)
        self._start(p)
        self._observe(p, True)
        self._seen = self._view(p, self._velocities(), m["robot_ok"], m["cell_ok"], _flow(m))

    def receive(self, m: dict) -> None:
        """The next measurement, consumed by the next `step`."""
        self._next = m

    def step(self, u: np.ndarray) -> np.ndarray:
        """The command for the last measurement (enveloped, delayed for the reported heading), then
        the received measurement becomes the current one; returns the command applied."""
        applied = self.actuator.command(u)
        if self.predictor is not None:
            self.predictor.record(self.u_sent)
        self.sent_heading, self.sent_frequency = field_command(float(self.u_sent[0]), float(self.u_sent[1]),
                                                               self.actuator.map, self.sent_heading)
        m, self._next = self._next, None
        # the frames since the last measurement, from t: a rig that skipped one reports it so
        frames = max(1, round((m["t"] - self._t_last) / self.dt))
        self.t, self._t_last = m["t"], m["t"]
        self.steps += 1
        p = self._positions(m, frames)
        if self.kalman is None:
            v = list(self.filter.update(p, frames))
        else:
            v = self._velocities()
        self._observe(p, frames != 1)
        self._seen = self._view(p, v, m["robot_ok"], m["cell_ok"], _flow(m))
        return applied

    def _positions(self, m: dict, frames: int | None) -> list[float]:
        """The positions (px) a controller sees: the measured ones, a missed object predicted; with
        the Kalman filter, its estimate predicted `ahead` frames (the camera's latency)."""
        if self.kalman is None:
            out = []
            for i, key in enumerate(("robot", "cell")):
                if m[key] is not None and m[f"{key}_ok"]:
                    out += [m[key][0], m[key][1]]
                elif frames is None:  # a first frame without the object: where it was placed
                    out += (self._seen.p_r if i == 0 else self._seen.p_c).tolist()
                else:  # predicted from the filter's velocity over the missed interval
                    q = self.filter.p[2 * i:2 * i + 2]
                    out += [q[0] + self.filter.v[2 * i] * frames * self.dt, q[1] + self.filter.v[2 * i + 1] * frames * self.dt]
            return out
        out = []
        ahead = self.kalman[2]
        for i, key in enumerate(("robot", "cell")):
            kf = self.kf[i]
            if frames is not None:
                for _ in range(frames):
                    kf.predict()
            if m[key] is not None and m[f"{key}_ok"]:
                if frames is None:
                    kf.reset(m[key])
                else:
                    kf.update(m[key])
            pos, _ = kf.ahead(ahead)
            out += [float(pos[0]), float(pos[1])]
        return out

    def observe(self) -> Observation:
        return self._seen

    def truth(self):
        return None

    def non_finite(self) -> str:
        o = self._seen
        values = (*o.p_r, *o.p_c, *o.v_r, *o.v_c, o.heading)
        return "" if all(math.isfinite(float(v)) for v in values) else "estimated state"

    def episode_stats(self) -> dict:
        return {}

    def draw_plant(self, ranges: dict, rng: np.random.Generator) -> dict:
        raise ValueError("task.plant_ranges is not allowed on a rig: its plant is what it is (serve with "
                         "task.randomize=false and no plant draws)")


def _flow(m: dict) -> float:
    return math.nan if m.get("flow_speed") is None else float(m["flow_speed"])


class Served:
    """The server's state between messages: one task, one controller, at most one episode.

    Args:
        task: a `PushingTask(judge="seen")` over a `WirePlant`.
        controller: any controller.
        info: the `info` reply's fields (controller, curve, dt, config).
        budget_s: the compute budget per request (s): a controller that can bound its solve
            (`set_time_limit`) is told so and falls back as it does on a failed solve; a reply
            later than it says `late`.
        log: called with each (request, reply, compute seconds) of a step, and with None at an
            episode's end (`micropush.rig.record.ServedLog`).
        max_skip: the most frames one step may advance the episode (its `t` past the last step's);
            beyond it the step is refused, so no message buys unbounded work (serve.max_skip).
        claim_after_s: an episode in progress belongs to the client holding its token; another
            client's reset replaces it only after it has had no step for this long (s).
        clock: () -> s, monotonic (injected by tests).
    """

    def __init__(self, task: PushingTask, controller: Controller, info: dict, budget_s: float | None = None, log=None,
                 max_skip: int = 60, claim_after_s: float = 30.0, clock=time.monotonic):
        if task.judge != "seen":
            raise ValueError("a served task judges on what it is sent: build it with task.judge=seen")
        self.task, self.controller, self.info, self.budget_s, self.log = task, controller, info, budget_s, log
        self.max_skip, self.claim_after_s, self.clock = int(max_skip), float(claim_after_s), clock
        self.token: str | None = None  # the episode's owner echoes it (a fresh random one per reset)
        self.active = 0.0              # the clock at the episode's last reset or step
        if budget_s is not None and hasattr(controller, "set_time_limit"):
            controller.set_time_limit(budget_s)
        self.episode = 0       # episodes started
        self.seed: int | None = None
        self.last_seq: int | None = None
        self.last_reply: dict | None = None
        self.u = np.zeros(2)   # the command of the last step, applied until the next message
        self.outcome = ""

    def handle(self, req: dict) -> dict:
        """A checked request (`protocol.parse`) -> its reply."""
        if req["type"] == "info":
            return {"v": VERSION, **self.info, "episode": self.episode, "seed": self.seed}
        if req["type"] == "reset":
            return self.reset(req["seed"], req.get("waypoint"), req.get("token"))
        return self.step(req)

    def reset(self, seed: int, waypoint: int | None = None, token: str | None = None) -> dict:
        """Start episode `seed` (the task's and controller's streams as an in-process episode's).
        An episode in progress is replaced only by its owner (`token`), or once idle for
        `claim_after_s`; the reply's `token` makes the caller the new episode's owner."""
        in_progress = self.seed is not None and not self.outcome
        idle = self.clock() - self.active
        if in_progress and token != self.token and idle < self.claim_after_s:
            raise ProtocolError(f"a reset is not allowed now: episode {self.episode} is in progress for another client "
                                f"(its owner resets with its token; any client may after {self.claim_after_s:g} s "
                                f"without a step, serve.claim_after_s)", "busy")
        if waypoint is not None and not waypoint < len(self.task.waypoints):
            n = len(self.task.waypoints)
            raise ProtocolError(f"waypoint={waypoint} is not allowed: the curve has {n} waypoints (0-{n - 1})")
        if self.seed is not None and self.log is not None:
            self.log(None, None, 0.0)  # the episode before, ended or not, is written
        task_rng, controller_rng = episode_rngs(seed)
        self.task.reset(task_rng)
        n = len(self.task.waypoints)
        if waypoint is not None:
            self.task.tracker.reset(waypoint)
        self.controller.reset(controller_rng)
        self.episode += 1
        self.seed, self.last_seq, self.last_reply, self.outcome = seed, None, None, ""
        self.token, self.active = secrets.token_hex(12), self.clock()
        self.u = np.zeros(2)
        return {"v": VERSION, "ok": True, "seed": seed, "episode": self.episode, "waypoint": self.task.tracker.index,
                "waypoints": n, "dt": self.task.plant.dt, "token": self.token}

    def step(self, req: dict) -> dict:
        seq = req["seq"]
        if self.seed is None:
            raise ProtocolError("a step is not allowed before a reset: send {type: reset, seed: N} first", "no_episode")
        if req["token"] != self.token:
            raise ProtocolError(f"token={req['token'][:8]!r}... is not allowed: episode {self.episode} belongs to "
                                "the client whose reset reply holds its token", "not_owner")
        if self.last_seq is not None:
            if seq == self.last_seq:
                return {**self.last_reply, "resent": True}  # a client's retry: the same answer, nothing stepped
            if seq < self.last_seq:
                raise ProtocolError(f"seq={seq} is not allowed: the last step served was seq {self.last_seq}")
            if self.outcome:
                raise ProtocolError(f"a step is not allowed after the episode ended ({self.outcome}): send a reset",
                                    "ended")
            if not req["t"] > self.task.plant.t:
                raise ProtocolError(f"t={req['t']:g} is not allowed: it must be after the last step's "
                                    f"t={self.task.plant.t:g}")
            frames = (req["t"] - self.task.plant.t) / self.task.plant.dt
            if frames > self.max_skip + 0.5:  # every skipped frame is predicted: the work a message buys is bounded
                raise ProtocolError(f"t={req['t']:g} is not allowed: {frames:.0f} frames after the last step's "
                                    f"t={self.task.plant.t:g}, at most serve.max_skip={self.max_skip}")
        self.active = self.clock()
        started = time.perf_counter()
        plant, task, controller = self.task.plant, self.task, self.controller
        if self.last_seq is None:
            plant.first(req)
            outcome = ""
        else:
            plant.receive(req)
            outcome = task.step(self.u).outcome
        fallbacks = controller.episode_stats().get("fallbacks", 0)
        if outcome:
            u = np.zeros(2)
            self.outcome = outcome
        else:
            u = np.asarray(controller.act(task.observe()), dtype=float)
        self.u = u
        compute = time.perf_counter() - started
        if outcome:  # nothing more is sent: the field the rig should hold is none
            sent, heading, freq = [0.0, 0.0], plant.sent_heading, 0.0
        else:
            sent = [float(x) for x in plant.actuator.enveloped_command(u)]
            heading, freq = field_command(sent[0], sent[1], plant.actuator.map, plant.sent_heading)
        reply = {"v": VERSION, "seq": seq, "u": sent, "heading": heading, "freq": freq, "phase": controller.phase,
                 "waypoint": task.tracker.index, "done": bool(outcome), "outcome": outcome or None,
                 "u_nominal": [float(x) for x in controller.nominal], "action": [float(x) for x in controller.action],
                 "compute_ms": compute * 1e3,
                 "fallback": controller.episode_stats().get("fallbacks", 0) > fallbacks}
        if self.budget_s is not None:
            reply["late"] = compute > self.budget_s
        if outcome:
            reply["episode"] = {k: (v.item() if hasattr(v, "item") else v) for k, v in controller.episode_stats().items()}
            if task.invalid:
                reply["invalid"] = task.invalid
        self.last_seq, self.last_reply = seq, reply
        if self.log is not None:
            self.log(req, reply, compute)
            if outcome:
                self.log(None, None, 0.0)
        return reply


# a served episode's columns beyond the recording contract's: the request's sequence number, the
# controller's compute time and the server's receive time (s since the server started)
TIMING = ("seq", "compute_ms", "received_s", "phase", "late", "fallback")


class ServedLog:
    """Every step request and its reply, one recording per episode (docs/rig.md, Contract 1, plus
    TIMING): `<dir>/episode_<n>.parquet` and its sidecar, for an episode that ended or was left by
    a reset, written by `write_ended` (the server calls it after sending the reply, so no reply
    waits for a file) and, for the episode in progress, by `close` (SIGTERM): never half a file.

    Args:
        out: the directory (made on the first write).
        meta: the sidecar's fields (`micropush.rig.recording.sidecar_meta`).
        served: the `Served` whose episodes are logged (for the seed and episode number).
    """

    def __init__(self, out, meta: dict, served: Served | None = None):
        from pathlib import Path

        self.out, self.meta, self.served = Path(out), meta, served
        self.rows: list[dict] = []
        self.ended: list[tuple[list[dict], int, int]] = []
        self.start = time.monotonic()
        self.written: list = []

    def __call__(self, req: dict | None, reply: dict | None, compute: float) -> None:
        if req is None:  # the episode ended, or a reset leaves it: written after the reply
            if self.rows:
                self.ended.append((self.rows, self.served.episode, self.served.seed))
            self.rows = []
            return
        r, c = req["robot"], req["cell"]
        self.rows.append({
            "t": req["t"], "frame": req["seq"], "robot_x": r[0] if r else math.nan, "robot_y": r[1] if r else math.nan,
            "cell_x": c[0] if c else math.nan, "cell_y": c[1] if c else math.nan, "robot_ok": req["robot_ok"],
            "cell_ok": req["cell_ok"], "heading": reply["heading"], "freq": reply["freq"], "u_x": reply["u"][0],
            "u_y": reply["u"][1], "flow_speed": _flow(req), "waypoint": reply["waypoint"], "seq": req["seq"],
            "compute_ms": compute * 1e3, "received_s": time.monotonic() - self.start, "phase": reply["phase"],
            "late": bool(reply.get("late", False)), "fallback": reply["fallback"],
            "outcome": reply["outcome"] or "",
        })

    def write_ended(self) -> None:
        """Write the episodes that ended since the last call, in a thread: the writer builds and
        writes its file between requests (a file is tens of ms of work; the request loop is not
        held for it, only, at worst, for an interpreter switch)."""
        import threading

        batch, self.ended = self.ended, []
        if batch:
            self._writers = [w for w in getattr(self, "_writers", []) if w.is_alive()]
            writer = threading.Thread(target=self._write_all, args=(batch,), name="micropush-recording")
            writer.start()
            self._writers.append(writer)

    def close(self) -> None:
        """Write everything logged, the episode in progress included, and wait for the writers."""
        self(None, None, 0.0)
        self.write_ended()
        for w in getattr(self, "_writers", []):
            w.join()

    def _write_all(self, batch: list) -> None:
        import sys

        for rows, episode, seed in batch:
            try:
                self._write(rows, episode, seed)
            except (OSError, ValueError) as e:  # the rig's loop goes on; the loss is said
                print(f"micropush.serve: error: the recording of episode {episode} was not written: {e}",
                      file=sys.stderr, flush=True)

    def _write(self, rows: list[dict], episode: int, seed: int) -> None:
        import pandas as pd

        from micropush.rig import recording

        outcome = rows[-1]["outcome"]
        df = pd.DataFrame(rows)
        path = self.out / f"episode_{episode:04d}.parquet"
        meta = {**self.meta, "seed": seed, "episode": episode, "outcome": outcome or None, "steps": len(df)}
        recording.write(df, path, meta, extra=TIMING)
        self.written.append(path)
