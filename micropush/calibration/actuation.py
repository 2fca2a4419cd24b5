"""The actuation alone from a robot-only frequency sweep: the lab's standard calibration, done so
that its lag, latency and speed-frequency map come with honest intervals.

A sweep holds the field's frequency for a few seconds at each of a series of values while its
heading turns (MagScope's control_action_data: 40 steps of ~300 frames, 0.1 to 40 Hz, Alpha
turning three circles a step). From it, on the recorded (uneven) clock:

1. steps: the runs of one frequency at least `min_step_s` long; each step's first `trim_s` are its
   transient and are not used for its speed;
2. the velocity between consecutive frames where the robot was detected in one track (px/s);
3. for each latency L (whole frames, enumerated): each step's speed, the median of the velocity
   along the heading sent L frames before; for each lag tau (a grid): the rolling velocity
   predicted by a first-order lag of that speed along that heading (each frame's own interval),
   and its squared error against the measured velocity, per step;
4. the latency and lag with the least error summed over the steps; the map: the per-step speeds
   made monotone (isotonic regression, weighted by frames) as a piecewise-linear table over the
   swept frequencies, (0 Hz, 0 px/s) added; the stuck threshold: the highest swept frequency
   whose speed stays below `stuck_factor` times how fast the robot wanders with no field; the
   proportional gain k (px/s per Hz): least squares of speed = k f over the steps;
5. intervals: a bootstrap over steps that re-chooses the latency in each resample, so that the
   lag's interval holds the latency's own uncertainty (it is not conditional on one latency).

Units: px (the recording's), s, Hz, rad.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.optimize import isotonic_regression


class SweepError(ValueError):
    """A recording that no actuation calibration can use; one line."""


@dataclass(frozen=True)
class Sweep:
    """One robot-only recording as arrays, frame k at row k (px, s, Hz, rad)."""

    t: np.ndarray
    robot: np.ndarray        # (N, 2), NaN where not detected
    robot_ok: np.ndarray
    track: np.ndarray        # which tracked object each row is (a jump starts another)
    freq: np.ndarray         # the command from frame k to k+1 (0 where none)
    heading: np.ndarray


def sweep_of(df, name: str) -> Sweep:
    t = df["t"].to_numpy(float)
    track = df["robot_track"].to_numpy(int) if "robot_track" in df else np.zeros(len(df), int)
    return Sweep(t, df[["robot_x", "robot_y"]].to_numpy(float), df["robot_ok"].to_numpy(bool), track,
                 np.nan_to_num(df["freq"].to_numpy(float)), np.nan_to_num(df["heading"].to_numpy(float)))


@dataclass(frozen=True)
class Steps:
    """The constant-frequency steps of a sweep: frequency, first and last frame (inclusive)."""

    freq: np.ndarray
    first: np.ndarray
    last: np.ndarray


def steps_of(sw: Sweep, min_step_s: float) -> Steps:
    change = np.flatnonzero(np.abs(np.diff(sw.freq)) > 1e-9) + 1
    first = np.r_[0, change]
    last = np.r_[change - 1, len(sw.freq) - 1]
    keep = (sw.t[last] - sw.t[first]) >= min_step_s
    return Steps(sw.freq[first][keep], first[keep], last[keep])


def velocities(sw: Sweep) -> tuple[np.ndarray, np.ndarray]:
    """The measured velocity over each frame interval k -> k+1 (px/s; (N-1, 2)) and where it is valid
    (the robot detected at both ends, one track)."""
    dt = np.diff(sw.t)
    v = np.diff(sw.robot, axis=0) / dt[:, None]
    ok = sw.robot_ok[1:] & sw.robot_ok[:-1] & (np.diff(sw.track) == 0) & np.isfinite(v).all(axis=1)
    return np.where(ok[:, None], v, 0.0), ok


def delayed(x: np.ndarray, L: int) -> np.ndarray:
    """What was sent L frames before each frame (nothing before the first: 0)."""
    return np.r_[np.zeros(L), x][: len(x)] if L else x


def lagged(target: np.ndarray, dt: np.ndarray, tau: float) -> np.ndarray:
    """The first-order lag v' = (T - v) / tau over each frame's own interval, exact for a target
    held over the interval; returns the mean velocity over each interval k -> k+1 ((N-1, 2)), from rest."""
    n = len(dt)
    out = np.empty((n, 2))
    if tau <= 0:
        return target[:n].copy()
    a = np.exp(-dt / tau)
    # the mean over the interval of v(s) = T + (v0 - T) e^{-s/tau}: T + (v0 - T) tau (1 - a) / dt
    m = tau * (1.0 - a) / dt
    vx = vy = 0.0
    tx, ty = target[:n, 0], target[:n, 1]
    for k in range(n):
        out[k, 0] = tx[k] + (vx - tx[k]) * m[k]
        out[k, 1] = ty[k] + (vy - ty[k]) * m[k]
        vx = tx[k] + (vx - tx[k]) * a[k]
        vy = ty[k] + (vy - ty[k]) * a[k]
    return out


@dataclass
class Tables:
    """Everything the bootstrap re-sums: per latency, each step's speed and frame count; per
    latency and lag, each step's summed squared velocity error and its frame count."""

    latencies: np.ndarray      # (nL,)
    taus: np.ndarray           # (nT,)
    speed: np.ndarray          # (nL, S) px/s
    count: np.ndarray          # (S,) frames used per step
    sse: np.ndarray            # (nL, nT, S) (px/s)^2
    noise_speed: float         # px/s: how fast the robot wanders with no field (`wander`)


def tables(sw: Sweep, st: Steps, latencies, taus, trim_s: float) -> Tables:
    dt = np.diff(sw.t)
    v, ok = velocities(sw)
    k = np.arange(len(dt))
    step_of = np.full(len(dt), -1)
    used = np.zeros(len(dt), bool)
    for i, (a, b) in enumerate(zip(st.first, st.last)):
        sel = (k >= a) & (k < b)  # intervals that start and end in the step
        step_of[sel] = i
        used |= sel & (sw.t[k] >= sw.t[a] + trim_s)
    used &= ok
    S = len(st.freq)
    count = np.bincount(step_of[used], minlength=S).astype(float)
    noise_speed = wander(sw)
    L_all, T_all = np.asarray(latencies, int), np.asarray(taus, float)
    speed = np.zeros((len(L_all), S))
    sse = np.zeros((len(L_all), len(T_all), S))
    order = np.argsort(st.freq)
    for i, L in enumerate(L_all):
        h = delayed(sw.heading, int(L))
        f = delayed(sw.freq, int(L))
        along = v[:, 0] * np.cos(h[:-1]) + v[:, 1] * np.sin(h[:-1])
        for s in range(S):
            m = used & (step_of == s)
            speed[i, s] = float(np.median(along[m])) if m.any() else np.nan
        # the speed each frame's (delayed) frequency asks for: its step's; none between steps
        lookup = np.interp(f, st.freq[order], np.nan_to_num(speed[i][order]))
        target = lookup[:, None] * np.c_[np.cos(h), np.sin(h)]
        target[f == 0] = 0.0
        for j, tau in enumerate(T_all):
            err = ((lagged(target, dt, float(tau)) - v) ** 2).sum(axis=1)
            sse[i, j] = np.bincount(step_of[used], weights=err[used], minlength=S)
    return Tables(L_all, T_all, speed, count, sse, noise_speed)


def wander(sw: Sweep, window_s: float = 1.0) -> float:
    """How fast the robot moves with no field (px/s): the median displacement over `window_s` (or
    the longest span a no-field run holds, at least a quarter of it) over its duration; on this
    time scale tracking noise averages out and what is left is drift and Brownian motion, which a
    rolling robot must beat to be said to roll."""
    k = np.flatnonzero(sw.robot_ok & (sw.freq == 0))
    if len(k) < 2:
        return float("nan")
    run = np.r_[0, np.cumsum((np.diff(k) != 1) | (np.diff(sw.track[k]) != 0))]  # contiguous no-field runs
    speeds = []
    for r in np.unique(run):
        idx = k[run == r]
        t = sw.t[idx]
        span = min(window_s, t[-1] - t[0])
        if span < window_s / 4:
            continue
        j = np.searchsorted(t, t + span - 1e-12)
        m = j < len(idx)
        d = np.hypot(*(sw.robot[idx[j[m]]] - sw.robot[idx[m]]).T) / (t[j[m]] - t[m])
        speeds.extend(d.tolist())
    return float(np.median(speeds)) if speeds else float("nan")


def monotone_map(freq: np.ndarray, speed: np.ndarray, weight: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The speeds made non-decreasing in frequency (weighted isotonic regression), with (0, 0)."""
    o = np.argsort(freq)
    f, s, w = freq[o], speed[o], np.maximum(weight[o], 1e-9)
    fit = isotonic_regression(s, weights=w, increasing=True).x
    fit = np.maximum(fit, 0.0)
    if f[0] > 0:
        f, fit = np.r_[0.0, f], np.r_[0.0, fit]
    else:
        fit[0] = 0.0  # no field, no rolling: what moves then is drift and noise
        fit = np.maximum.accumulate(fit)
    return f, fit


def proportional(freq: np.ndarray, speed: np.ndarray, weight: np.ndarray) -> float:
    """k of speed = k f, weighted least squares (px/s per Hz)."""
    return float(np.sum(weight * freq * speed) / np.sum(weight * freq ** 2))


def stuck_threshold(f: np.ndarray, s: np.ndarray, speed_floor: float) -> float:
    """The highest swept frequency below which the map's speed stays under speed_floor (Hz; 0 where none)."""
    below = s < speed_floor
    if not below[1:].any() or not below[1]:
        return 0.0
    k = int(np.argmin(below[1:])) if not below[1:].all() else len(s) - 1
    return float(f[k])


def choose(tb: Tables, rows: np.ndarray) -> tuple[int, float]:
    """The latency index and the lag (s) with the least error over the (resampled) steps: the best
    grid lag refined by a parabola through it and its neighbours in log lag (the grid's own spacing
    would otherwise be the lag's resolution, and its interval collapse onto one grid value)."""
    total = tb.sse[:, :, rows].sum(axis=2)
    i, j = np.unravel_index(int(np.argmin(total)), total.shape)
    tau = float(tb.taus[j])
    if 0 < j - 1 and j + 1 < len(tb.taus) and tb.taus[j - 1] > 0:
        x = np.log(tb.taus[j - 1: j + 2])
        y = total[i, j - 1: j + 2]
        a = np.polyfit(x, y, 2)
        if a[0] > 0:
            tau = float(np.exp(np.clip(-a[1] / (2 * a[0]), x[0], x[2])))
    return int(i), tau


def estimate(tb: Tables, st: Steps, rows: np.ndarray, stuck_factor: float) -> dict:
    i, tau = choose(tb, rows)
    speed, w = tb.speed[i, rows], tb.count[rows]
    good = np.isfinite(speed) & (w > 0)
    f, s = monotone_map(st.freq[rows][good], speed[good], w[good])
    # a resample may draw a step twice: one table row per distinct frequency
    f, idx = np.unique(f, return_index=True)
    s = s[idx]
    moving = st.freq[rows][good] > 0
    k = proportional(st.freq[rows][good][moving], speed[good][moving], w[good][moving])
    return {"latency_steps": int(tb.latencies[i]), "tau_act": tau, "k": k,
            "map_freq": f, "map_speed": s, "stuck_hz": stuck_threshold(f, s, stuck_factor * tb.noise_speed)}


def calibrate(sw: Sweep, *, latencies, taus, trim_s: float, min_step_s: float, stuck_factor: float,
              bootstrap: int, seed: int, name: str, split: str | None = None) -> dict:
    """The actuation of one sweep: latency (frames), lag (s), the proportional gain and the
    monotone map, each with a 95% bootstrap interval over steps (the latency re-chosen in each).

    split: None fits every step; "even" or "odd" fits those steps (in frequency order) only and
    predicts the others' median speeds with the map and with the proportional gain ("heldout_steps")."""
    st = steps_of(sw, min_step_s)
    moving = st.freq > 0
    if len(np.unique(st.freq[moving])) < 3:
        raise SweepError(f"{name} is not allowed for an actuation calibration: it holds "
                         f"{len(np.unique(st.freq[moving]))} field frequenc(ies) held at least {min_step_s:g} s "
                         "(a sweep steps through at least 3)")
    tb = tables(sw, st, latencies, taus, trim_s)
    if not np.isfinite(tb.noise_speed):
        raise SweepError(f"{name} is not allowed for an actuation calibration: the robot is not seen in any frame "
                         "without a field (0 Hz), where the speed noise is measured")
    # the steps with frames left to measure once each step's transient is trimmed
    usable = (tb.count > 0) & np.isfinite(tb.speed).all(axis=0)
    if len(np.unique(st.freq[usable & moving])) < 3:
        raise SweepError(f"calibration.actuation.trim_s={trim_s:g} is not allowed for {name}: it leaves "
                         f"{len(np.unique(st.freq[usable & moving]))} field frequenc(ies) with frames to measure after "
                         "each step's transient (at least 3)")
    order = np.argsort(st.freq, kind="stable")
    order = order[usable[order]]
    if split is None:
        rows, held = np.flatnonzero(usable), np.array([], int)
    elif split in ("even", "odd"):
        pick = 0 if split == "even" else 1
        rows, held = np.sort(order[pick::2]), np.sort(order[1 - pick::2])
    else:
        raise SweepError(f"split={split!r} is not allowed: null, even or odd")
    best = estimate(tb, st, rows, stuck_factor)
    rng = np.random.default_rng(seed)
    draws = [estimate(tb, st, rng.choice(rows, len(rows)), stuck_factor) for _ in range(bootstrap)]

    def interval(key):
        vals = np.array([d[key] for d in draws], float)
        return [float(np.percentile(vals, 2.5)), float(np.percentile(vals, 97.5))] if len(vals) else None

    # the map's interval at each of its frequencies: the resampled maps interpolated there
    maps = np.array([np.interp(best["map_freq"], d["map_freq"], d["map_speed"]) for d in draws]) if draws else None
    i = int(np.flatnonzero(tb.latencies == best["latency_steps"])[0])
    out = {
        "steps": int(len(rows)), "split": split, "frequencies_hz": st.freq[rows].tolist(),
        "step_speed_px_s": tb.speed[i, rows].tolist(), "step_frames": tb.count[rows].astype(int).tolist(),
        "noise_speed_px_s": tb.noise_speed,
        "values": {"latency_steps": best["latency_steps"], "tau_act": best["tau_act"], "k_px_s_per_hz": best["k"],
                   "stuck_hz": best["stuck_hz"]},
        "intervals": {k: interval(src) for k, src in (("latency_steps", "latency_steps"), ("tau_act", "tau_act"),
                                                       ("k_px_s_per_hz", "k"), ("stuck_hz", "stuck_hz"))},
        "latency_choices": {str(int(L)): int(sum(d["latency_steps"] == L for d in draws)) for L in tb.latencies},
        "speed_map": {"freq_hz": best["map_freq"].tolist(), "speed_px_s": best["map_speed"].tolist()},
        "speed_map_interval": ([np.percentile(maps, 2.5, axis=0).tolist(), np.percentile(maps, 97.5, axis=0).tolist()]
                               if maps is not None else None),
        "loss_by_latency": {str(int(L)): float(tb.sse[j][:, rows].sum(axis=1).min()) for j, L in enumerate(tb.latencies)},
    }
    if len(held):
        f = st.freq[held]
        out["heldout_steps"] = {"freq_hz": f.tolist(), "measured_px_s": tb.speed[i, held].tolist(),
                                "map_px_s": np.interp(f, best["map_freq"], best["map_speed"]).tolist(),
                                "proportional_px_s": (best["k"] * f).tolist()}
    return out


def tau_grid(lo: float, hi: float, n: int) -> np.ndarray:
    """0 (no lag) and n log-spaced lags in [lo, hi] s."""
    return np.r_[0.0, np.geomspace(lo, hi, n)] if lo > 0 else np.linspace(lo, hi, n)


def check_sweep(df, name: str) -> None:
    if "cell_ok" in df and df["cell_ok"].any():
        raise SweepError(f"{name} is not allowed as a robot-only sweep: the cell is detected in it")
    if not df["robot_ok"].any():
        raise SweepError(f"{name} is not allowed: the robot is detected in no frame")
    if math.isnan(float(df["freq"].max())):
        raise SweepError(f"{name} is not allowed for an actuation calibration: it records no command (freq)")
