"""Closed-form first guesses for the fit, and the noise floor of a recording.

- Gain and latency: the lab fits free rolling speed against frequency as a line; with commands
  that switch every ~0.1 s a segment never settles, so the same line is fitted to the command
  passed through the nominal lag: the measured free-robot velocity against it, shifted by each
  candidate latency, least squares; the latency with the smallest residual, and its slope.
- Flow coupling: the free cell's and robot's velocity against the recorded flow at their
  positions (the robot's command part removed), least squares.
- Noise floor: the position noise sigma_p from second differences of the free cell's track
  (their variance and lag-1 covariance give sigma_p^2 and the Brownian increment); a rollout
  restarted from a noisy state then misses by sqrt(2 (2 sigma_p^2 + 2 D k dt)) px after k frames
  even with the true plant.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.signal import lfilter

from micropush.calibration.rollouts import Fixed, Track
from micropush.sim.channel import profile_array


def _profile(fx: Fixed, xy: np.ndarray) -> tuple[np.ndarray, float, float]:
    half_width, y0, axis = fx.channel
    dx, dy = math.cos(math.radians(axis)), math.sin(math.radians(axis))
    return profile_array(xy[:, 0], xy[:, 1], dx, dy, y0, half_width), dx, dy


def _free(tr: Track, fx: Fixed, margin: float = 2.0) -> np.ndarray:
    """Frames k where both are detected at k and k+1 and far enough apart for no near field."""
    gap = np.hypot(*(tr.cell - tr.robot).T) - (fx.robot_radius + fx.cell_radius)
    ok = tr.robot_ok & tr.cell_ok & (np.nan_to_num(gap, nan=-1.0) > fx.near_field_gap + margin)
    return ok[:-1] & ok[1:]


def first_guesses(tracks: list[Track], fx: Fixed, nominal: dict, latencies: range) -> dict:
    """{gain_factor, latency_steps, flow_coupling_robot, flow_coupling_cell}: the closed-form
    estimates (only those the recordings support: a flow coupling needs a recorded flow)."""
    tau = float(nominal["tau_act"])
    rows = {d: ([], []) for d in latencies}
    cell_a, cell_b = [], []
    for tr in tracks:
        a = math.exp(-tr.dt / tau) if tau > 0 else 0.0
        f, h = np.nan_to_num(tr.freq), np.nan_to_num(tr.heading)
        free = _free(tr, fx)
        v = np.diff(tr.robot, axis=0) / tr.dt
        vc = np.diff(tr.cell, axis=0) / tr.dt
        pr, dx, dy = _profile(fx, tr.robot[:-1])
        pc, _, _ = _profile(fx, tr.cell[:-1])
        flow = tr.flow[:-1]
        for d in latencies:
            fd = np.concatenate([np.zeros(d), f])[: len(f)]
            hd = np.concatenate([np.zeros(d), h])[: len(h)]
            bx, by = fx.k_f * fd * np.cos(hd), fx.k_f * fd * np.sin(hd)
            # the mean lagged velocity over frame k: the filter state at k and k+1, averaged
            sx, sy = lfilter([0.0, 1.0 - a], [1.0, -a], bx), lfilter([0.0, 1.0 - a], [1.0, -a], by)
            mx, my = 0.5 * (sx[:-1] + sx[1:]), 0.5 * (sy[:-1] + sy[1:])
            X = np.concatenate([np.stack([mx, flow * pr * dx], 1)[free], np.stack([my, flow * pr * dy], 1)[free]])
            y = np.concatenate([v[free, 0], v[free, 1]])
            rows[d][0].append(X)
            rows[d][1].append(y)
        cell_a.append(np.concatenate([(flow * pc * dx)[free], (flow * pc * dy)[free]]))
        cell_b.append(np.concatenate([vc[free, 0], vc[free, 1]]))
    out = {}
    fits = {}
    for d, (Xs, ys) in rows.items():
        X, y = np.concatenate(Xs), np.concatenate(ys)
        if len(y) < 10:
            continue
        has_flow = np.abs(X[:, 1]).max() > 0
        cols = X if has_flow else X[:, :1]
        coef, *_ = np.linalg.lstsq(cols, y, rcond=None)
        fits[d] = (float(np.mean((cols @ coef - y) ** 2)), coef, has_flow)
    if fits:
        d = min(fits, key=lambda k: fits[k][0])
        _, coef, has_flow = fits[d]
        out["latency_steps"] = int(d)
        out["gain_factor"] = float(coef[0])
        if has_flow:
            out["flow_coupling_robot"] = float(coef[1])
    a, b = np.concatenate(cell_a), np.concatenate(cell_b)
    if len(a) >= 10 and np.abs(a).max() > 0:
        out["flow_coupling_cell"] = float(a @ b / (a @ a))
    return out


def _second_diff_stats(x: np.ndarray, use: np.ndarray) -> tuple[float, float, int]:
    """sigma_p^2 and the Brownian increment variance per frame q from a track's second differences
    at the frames `use` marks (k-1, k, k+1, k+2 all usable): var = 2q + 6 s2, lag-1 cov = -q - 4 s2."""
    d2 = x[2:] - 2 * x[1:-1] + x[:-2]  # d2[k] centred on frame k + 1
    ok = use[:-2] & use[1:-1] & use[2:]
    pair = ok[:-1] & ok[1:]
    if pair.sum() < 20:
        return math.nan, math.nan, 0
    var = float(np.mean(d2[:-1][pair] ** 2 + d2[1:][pair] ** 2) / 2.0)
    c1 = float(np.mean(d2[:-1][pair] * d2[1:][pair]))
    s2 = -c1 - var / 2.0
    q = 3.0 * c1 + 2.0 * var
    return max(s2, 0.0), max(q, 0.0), int(pair.sum())


def noise(tracks: list[Track], fx: Fixed) -> dict:
    """{position_noise (px), q_cell (px^2 per frame, per axis), points}: the recording's position
    noise and the free cell's Brownian increment, from the free cell's second differences (its
    motion is the smooth flow alone; the robot's is not, under switching commands)."""
    s2s, qc, n = [], [], 0
    for tr in tracks:
        free = np.append(_free(tr, fx), False)
        for axis in (0, 1):
            s2, q, k = _second_diff_stats(tr.cell[:, axis], free)
            if k:
                s2s.append(s2)
                qc.append(q)
                n += k
    s2 = float(np.mean(s2s)) if s2s else math.nan
    return {"position_noise": math.sqrt(s2) if s2 == s2 else math.nan, "q_cell": float(np.mean(qc)) if qc else math.nan,
            "points": n}


def floor(position_noise: float, diffusion: tuple[float, float], dt: float, horizon: int) -> float:
    """The RMS error (px) a perfect model would have over a rollout of `horizon` frames, robot and
    cell points alike, from a start and targets with position noise sigma_p (px) and Brownian motion
    of D_r, D_c (px^2/s): sqrt(mean_k 2 (2 sigma_p^2 + 2 D k dt))."""
    k = np.arange(1, horizon + 1)
    s2 = position_noise ** 2
    return float(np.sqrt(np.mean([np.mean(2.0 * (2.0 * s2 + 2.0 * D * k * dt)) for D in diffusion])))
