"""Short rollouts of the simulator's physics restarted from recorded states: what a fit compares.

A calibration asks, for a candidate plant, where robot and cell would be a few frames after each
recorded state under the recorded commands. `Replay` answers for a whole population of candidate
plants and every window of every recording at once: the state is (members, windows) arrays and
one substep is a few dozen numpy operations, where `micropush.sim.simulator.Simulator` steps one
episode in Python floats. It is the same physics (model.md sections 1-5) without the Brownian
motion (a prediction is the expected motion), and `tests/test_calibration.py` proves it equal to
the simulator stepped with zero diffusion and the recorded flow (`RecordedFlow`) to 1e-9 px.

The rolling velocity's lag depends only on the commands, so its state at each window's start is
computed once per candidate over the whole recording (a first-order filter, `scipy.signal.lfilter`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.signal import lfilter

from micropush.sim.channel import profile_array
from micropush.sim.simulator import mobility_weights


@dataclass(frozen=True)
class Track:
    """One recording as arrays (px, s, rad, Hz), frame k at row k.

    Attributes:
        robot, cell: (N, 2) tracked positions; NaN where not detected.
        robot_ok, cell_ok: (N,) detections.
        freq, heading: (N,) the command sent from frame k to k+1 (freq 0 where none).
        flow: (N,) the measured centreline speed during frame k (0 where none is recorded).
        dt: the frame interval (s).
    """

    robot: np.ndarray
    cell: np.ndarray
    robot_ok: np.ndarray
    cell_ok: np.ndarray
    freq: np.ndarray
    heading: np.ndarray
    flow: np.ndarray
    dt: float

    def __len__(self) -> int:
        return len(self.freq)


@dataclass(frozen=True)
class Windows:
    """Which frames start a rollout: (recording index, start frame) pairs, each `horizon` frames long."""

    rec: np.ndarray
    start: np.ndarray
    horizon: int

    def __len__(self) -> int:
        return len(self.start)

    def take(self, idx: np.ndarray) -> "Windows":
        return Windows(self.rec[idx], self.start[idx], self.horizon)


def windows(tracks: list[Track], horizon: int, stride: int) -> Windows:
    """Rollout starts every `stride` frames where both objects are detected and `horizon` frames
    follow, from one stride in: before it, the lag and the latency still hold commands sent before
    the recording began, which it does not show."""
    rec, start = [], []
    for i, tr in enumerate(tracks):
        for s in range(stride, len(tr) - horizon, stride):
            if tr.robot_ok[s] and tr.cell_ok[s]:
                rec.append(i)
                start.append(s)
    return Windows(np.asarray(rec, dtype=int), np.asarray(start, dtype=int), int(horizon))


@dataclass(frozen=True)
class Fixed:
    """The plant quantities a fit does not vary (simulator keys; px, s)."""

    k_f: float
    n_sub: int
    half_extent: float
    robot_radius: float
    cell_radius: float
    near_field_gap: float
    lubrication_length: float
    touch_gap: float
    channel: tuple[float, float, float]  # half_width, centreline_y, axis_deg

    @classmethod
    def from_simulator(cls, sim, channel: tuple[float, float, float]) -> "Fixed":
        return cls(float(sim["k_f"]), int(sim["n_sub"]), float(sim["half_extent"]), float(sim["robot_radius"]),
                   float(sim["cell_radius"]), float(sim["near_field_gap"]), float(sim["lubrication_length"]),
                   float(sim["touch_gap"]), tuple(float(c) for c in channel))


class Replay:
    """Predicted positions of every window under a population of candidate plants.

    Args:
        tracks: the recordings; wins: where rollouts start; fixed: what is not fitted.
        samples: 0, the expected motion without Brownian motion; K > 0, the mean of K rollouts with
            it (diffusion: D_r, D_c in px^2/s), the same draws for every candidate and call (common
            random numbers, so the loss is a deterministic function of the plant). In contact the
            Brownian motion is rectified (only an approach is removed, so it pushes the bodies
            apart on average), which a rollout without it cannot show: a fit without it biases the
            mobility ratio and the friction.
        seed: the draws' seed.
    """

    def __init__(self, tracks: list[Track], wins: Windows, fixed: Fixed, samples: int = 0,
                 diffusion: tuple[float, float] = (0.0, 0.0), seed: int = 0):
        self.tracks, self.wins, self.fixed = tracks, wins, fixed
        self.samples, self.diffusion = int(samples), (float(diffusion[0]), float(diffusion[1]))
        H = wins.horizon
        frames = wins.start[:, None] + np.arange(H + 1)[None, :]  # (W, H+1): the start and what follows
        self.frames = frames
        get = lambda name: np.stack([getattr(tracks[r], name)[f] for r, f in zip(wins.rec, frames)])  # noqa: E731
        if len(wins):
            self.robot, self.cell = get("robot"), get("cell")  # (W, H+1, 2)
            self.robot_ok, self.cell_ok = get("robot_ok"), get("cell_ok")  # (W, H+1)
            self.flow = get("flow")  # (W, H+1)
        self.dt = tracks[0].dt if tracks else 1.0
        K = max(self.samples, 1)
        self.noise = (np.random.default_rng(seed).standard_normal((wins.horizon, fixed.n_sub, 4, len(wins) * K))
                      if self.samples else None)

    def _commands(self, gain: np.ndarray, tau: np.ndarray, latency: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Per member: the rolling targets of each window's frames (P, W, H, 2 as tx, ty) and the
        lagged rolling velocity at each window's start (P, W, 2)."""
        P, H = len(gain), self.wins.horizon
        W = len(self.wins)
        tx, ty = np.zeros((P, W, H)), np.zeros((P, W, H))
        v0 = np.zeros((P, W, 2))
        for r, tr in enumerate(self.tracks):
            sel = np.flatnonzero(self.wins.rec == r)
            if len(sel) == 0:
                continue
            f = np.nan_to_num(tr.freq, nan=0.0)
            h = np.nan_to_num(tr.heading, nan=0.0)
            # the command in effect during frame k was sent at frame k - latency (nothing before)
            f = np.concatenate([np.zeros(latency), f])[: len(f)]
            h = np.concatenate([np.zeros(latency), h])[: len(h)]
            bx, by = self.fixed.k_f * f * np.cos(h), self.fixed.k_f * f * np.sin(h)  # at gain 1
            frames = self.frames[sel, :H]
            starts = self.wins.start[sel]
            for p in range(P):
                a = math.exp(-tr.dt / tau[p]) if tau[p] > 0 else 0.0
                # v_{k+1} = a v_k + (1 - a) T_k with v_0 = 0: the lag over a whole frame
                vx = lfilter([0.0, 1.0 - a], [1.0, -a], bx)
                vy = lfilter([0.0, 1.0 - a], [1.0, -a], by)
                v0[p, sel, 0], v0[p, sel, 1] = gain[p] * vx[starts], gain[p] * vy[starts]
                tx[p, sel], ty[p, sel] = gain[p] * bx[frames], gain[p] * by[frames]
        return tx, ty, v0

    def predict(self, params: dict[str, np.ndarray], latency: int) -> tuple[np.ndarray, np.ndarray]:
        """Predicted robot and cell positions (P, W, H, 2) after each of the H frames of each window,
        for P candidate plants (`params`: the fittable quantities of micropush.schema.calibration but
        latency_steps, each a (P,) array)."""
        return self.moments(params, latency)[:2]

    def moments(self, params: dict[str, np.ndarray], latency: int) -> tuple[np.ndarray, ...]:
        """`predict`'s positions, and the variance of each (px^2, summed over x and y; (P, W, H) for
        robot and cell) that comes from taking the mean of `samples` rollouts rather than the
        expectation: the draws' variance over their number (zero with fewer than two)."""
        fx = self.fixed
        gain = np.asarray(params["gain_factor"], dtype=float)
        P, W, H = len(gain), len(self.wins), self.wins.horizon
        tau = np.asarray(params["tau_act"], dtype=float)
        tx, ty, v0 = self._commands(gain, tau, latency)
        K = max(self.samples, 1)
        if K > 1:  # each window K times over, its own draws each
            tx, ty, v0 = np.repeat(tx, K, axis=1), np.repeat(ty, K, axis=1), np.repeat(v0, K, axis=1)
        w_r, w_c = mobility_weights(np.asarray(params["mobility_ratio"], dtype=float)[:, None])
        c_r = np.asarray(params["flow_coupling_robot"], dtype=float)[:, None]
        c_c = np.asarray(params["flow_coupling_cell"], dtype=float)[:, None]
        scale = np.asarray(params["flow_scale"], dtype=float)[:, None]
        mu_s = np.asarray(params["mu_static"], dtype=float)[:, None]
        mu_k = np.asarray(params["mu_kinetic"], dtype=float)[:, None]
        n_sub = fx.n_sub
        h = self.dt / n_sub
        lag = np.where(tau > 0, 1.0 - np.exp(-h / np.where(tau > 0, tau, 1.0)), 1.0)[:, None]
        R = fx.robot_radius + fx.cell_radius
        lim_r, lim_c = fx.half_extent - fx.robot_radius, fx.half_extent - fx.cell_radius
        half_width, y0, axis = fx.channel
        dx, dy = math.cos(math.radians(axis)), math.sin(math.radians(axis))
        h_nf, h_touch, ell = fx.near_field_gap, fx.touch_gap, fx.lubrication_length

        def profile(x, y):
            return profile_array(x, y, dx, dy, y0, half_width)

        start = lambda a: np.broadcast_to(np.repeat(a, K), (P, W * K)).copy()  # noqa: E731
        rx, ry = start(self.robot[:, 0, 0]), start(self.robot[:, 0, 1])
        cx, cy = start(self.cell[:, 0, 0]), start(self.cell[:, 0, 1])
        flow = np.repeat(self.flow, K, axis=0)
        b_r, b_c = math.sqrt(2.0 * self.diffusion[0] / h), math.sqrt(2.0 * self.diffusion[1] / h)
        vrx, vry = v0[..., 0].copy(), v0[..., 1].copy()
        out_r, out_c = np.empty((P, W * K, H, 2)), np.empty((P, W * K, H, 2))
        for k in range(H):
            u = scale * flow[None, :, k]  # (P, W) centreline speed felt during frame k
            tkx, tky = tx[:, :, k], ty[:, :, k]
            for j in range(n_sub):
                vrx = vrx + lag * (tkx - vrx)
                vry = vry + lag * (tky - vry)
                mr, mc = u * profile(rx, ry), u * profile(cx, cy)
                ax, ay = vrx + c_r * mr * dx, vry + c_r * mr * dy
                bx, by = c_c * mc * dx, c_c * mc * dy
                if self.noise is not None:
                    n = self.noise[k, j]
                    ax, ay, bx, by = ax + b_r * n[0], ay + b_r * n[1], bx + b_c * n[2], by + b_c * n[3]
                ddx, ddy = cx - rx, cy - ry
                dist = np.hypot(ddx, ddy)
                gap = dist - R
                safe = np.where(dist > 0.0, dist, 1.0)
                nx, ny = ddx / safe, ddy / safe
                vn = (ax - bx) * nx + (ay - by) * ny
                near = (gap < h_nf) & (dist > 0.0) & (vn > 0.0)
                touch = near & (gap <= h_touch)
                phi = np.where(touch, 0.0, gap / np.where(near & ~touch, gap + ell, 1.0))
                removed = np.where(near, vn * (1.0 - phi), 0.0)
                ax, ay = ax - w_r * removed * nx, ay - w_r * removed * ny
                bx, by = bx + w_c * removed * nx, by + w_c * removed * ny
                vt = -(ax - bx) * ny + (ay - by) * nx
                stick = np.abs(vt) <= mu_s * vn
                dvt = np.where(touch, np.where(stick, vt, np.copysign(mu_k * vn, vt)), 0.0)
                ax, ay = ax + w_r * dvt * ny, ay - w_r * dvt * nx
                bx, by = bx - w_c * dvt * ny, by + w_c * dvt * nx
                rx, ry = rx + ax * h, ry + ay * h
                cx, cy = cx + bx * h, cy + by * h
                ddx, ddy = cx - rx, cy - ry
                dist = np.hypot(ddx, ddy)
                over = np.where((R - dist > 0.0) & (dist > 0.0), R - dist, 0.0)
                safe = np.where(dist > 0.0, dist, 1.0)
                nx, ny = ddx / safe, ddy / safe
                rx, ry = rx - w_r * over * nx, ry - w_r * over * ny
                cx, cy = cx + w_c * over * nx, cy + w_c * over * ny
                rx, ry = np.clip(rx, -lim_r, lim_r), np.clip(ry, -lim_r, lim_r)
                cx, cy = np.clip(cx, -lim_c, lim_c), np.clip(cy, -lim_c, lim_c)
                walled = (np.abs(cx) == lim_c) | (np.abs(cy) == lim_c)
                if walled.any():  # a wall holds the cell: the robot alone gives way
                    ddx, ddy = cx - rx, cy - ry
                    dist = np.hypot(ddx, ddy)
                    push = walled & (dist > 0.0) & (dist < R)
                    safe = np.where(dist > 0.0, dist, 1.0)
                    rx = np.where(push, rx - (R - dist) * ddx / safe, rx)
                    ry = np.where(push, ry - (R - dist) * ddy / safe, ry)
            out_r[:, :, k, 0], out_r[:, :, k, 1] = rx, ry
            out_c[:, :, k, 0], out_c[:, :, k, 1] = cx, cy
        if K == 1:
            return out_r, out_c, np.zeros((P, W, H)), np.zeros((P, W, H))
        out_r, out_c = out_r.reshape(P, W, K, H, 2), out_c.reshape(P, W, K, H, 2)
        var = lambda a: a.var(axis=2, ddof=1).sum(axis=-1) / K  # noqa: E731
        return out_r.mean(axis=2), out_c.mean(axis=2), var(out_r), var(out_c)

    def errors(self, params: dict[str, np.ndarray], latency: int) -> tuple[np.ndarray, np.ndarray]:
        """Prediction errors (P, W, H + H) in px, robot then cell, against the recording, and the
        (W, H + H) mask of the points that count (the object was detected there). An error may be
        NaN or inf where a candidate's rollout is not finite, and that point counts."""
        e, ok, _ = self.errors_and_spread(params, latency)
        return e, ok

    def errors_and_spread(self, params: dict[str, np.ndarray], latency: int) -> tuple[np.ndarray, ...]:
        """`errors`, and the (P, W, H + H) variance of each prediction from its finite number of
        draws (px^2, `moments`), robot then cell."""
        pr, pc, vr, vc = self.moments(params, latency)
        with np.errstate(invalid="ignore"):
            er = np.hypot(*(pr - np.nan_to_num(self.robot[None, :, 1:])).transpose(3, 0, 1, 2))
            ec = np.hypot(*(pc - np.nan_to_num(self.cell[None, :, 1:])).transpose(3, 0, 1, 2))
        ok = np.concatenate([self.robot_ok[:, 1:], self.cell_ok[:, 1:]], axis=1)
        return np.concatenate([er, ec], axis=2), ok, np.concatenate([vr, vc], axis=2)


def track(df, meta: dict, name: str) -> Track:
    """A recording (`micropush.rig.recording.read`) as arrays, refused in one line (ValueError) where
    its frames are not evenly spaced: a rollout steps a fixed frame interval."""
    t = df["t"].to_numpy(dtype=float)
    dt = 1.0 / float(meta["frame_rate"]) if meta.get("frame_rate") else float(np.median(np.diff(t))) if len(t) > 1 else 1.0
    if len(t) > 1:
        off = np.abs(np.diff(t) - dt)
        if off.max() > 0.25 * dt:
            row = int(np.argmax(off)) + 1
            raise ValueError(f"{name} is not allowed for a calibration: its frames are not evenly spaced at {1 / dt:g} fps "
                             f"(row {row}: {t[row] - t[row - 1]:.4g} s after the one before); split it at the gap")
    xy = lambda a, b: np.array(df[[a, b]].to_numpy(dtype=float))  # noqa: E731  (a writable copy)
    robot_ok, cell_ok = df["robot_ok"].astype(bool).to_numpy(), df["cell_ok"].astype(bool).to_numpy()
    robot, cell = xy("robot_x", "robot_y"), xy("cell_x", "cell_y")
    robot[~robot_ok], cell[~cell_ok] = np.nan, np.nan
    flow = df["flow_speed"].to_numpy(dtype=float) if "flow_speed" in df else np.zeros(len(df))
    return Track(robot, cell, robot_ok, cell_ok, np.nan_to_num(df["freq"].to_numpy(dtype=float)),
                 np.nan_to_num(df["heading"].to_numpy(dtype=float)), np.nan_to_num(flow), dt)
