"""Closed reference curves sampled as waypoints (px), centred at the origin.

Each function returns an (N, 2) float array ordered along the direction of travel.
"""

from __future__ import annotations

import numpy as np

from micropush.units import UM_PER_PX


def _check_n(n_waypoints: int) -> int:
    if int(n_waypoints) != n_waypoints or n_waypoints < 3:
        raise ValueError(f"curve.n_waypoints={n_waypoints} is not allowed: need an integer >= 3")
    return int(n_waypoints)


def circle(n_waypoints: int, radius: float) -> np.ndarray:
    """Circle of `radius` px, counter-clockwise from (radius, 0)."""
    n = _check_n(n_waypoints)
    t = 2.0 * np.pi * np.arange(n) / n
    return radius * np.stack([np.cos(t), np.sin(t)], axis=1)


def clover(n_waypoints: int, a: float, b: float) -> np.ndarray:
    """Two orthogonal lemniscates joined at the origin (the paper's training curve).

    gamma0(t) = [a sin t, b sin t cos t] for t in [0, 2 pi), then R90 gamma0(t); half of the
    waypoints on each, both starting at the origin, so the lap turns 90 degrees at each junction.
    """
    n = _check_n(n_waypoints)
    if n % 2:
        raise ValueError(f"curve.n_waypoints={n} is not allowed for clover: need an even number (half per lobe pair)")
    t = 2.0 * np.pi * np.arange(n // 2) / (n // 2)
    g0 = np.stack([a * np.sin(t), b * np.sin(t) * np.cos(t)], axis=1)
    g1 = np.stack([-g0[:, 1], g0[:, 0]], axis=1)  # R90 [x, y] = [-y, x]
    return np.concatenate([g0, g1])


def square(n_waypoints: int, side: float) -> np.ndarray:
    """Square of `side` px, counter-clockwise from the corner (side/2, -side/2); corners are waypoints."""
    n = _check_n(n_waypoints)
    if n % 4:
        raise ValueError(f"curve.n_waypoints={n} is not allowed for square: need a multiple of 4")
    m, h = n // 4, side / 2.0
    s = np.arange(m) / m
    corners = np.array([[h, -h], [h, h], [-h, h], [-h, -h]])
    sides = [corners[i] + s[:, None] * (corners[(i + 1) % 4] - corners[i]) for i in range(4)]
    return np.concatenate(sides)


def tangents(waypoints: np.ndarray, closed: bool = True) -> np.ndarray:
    """Unit tangent of segment i -> i+1 (mod N) for each waypoint, shape (N, 2); on an open curve
    the last waypoint keeps the last segment's tangent."""
    d = np.roll(waypoints, -1, axis=0) - waypoints
    if not closed:
        d[-1] = d[-2]
    return d / np.linalg.norm(d, axis=1, keepdims=True)


# --------------------------------------------------------------------------- families
def ellipse(n_waypoints: int, a: float, b: float) -> np.ndarray:
    """Ellipse of semi-axes a (x) and b (y) px, counter-clockwise from (a, 0), resampled by arc length."""
    t = np.linspace(0.0, 2.0 * np.pi, 2000, endpoint=False)
    return resample(np.stack([a * np.cos(t), b * np.sin(t)], axis=1), _check_n(n_waypoints))


def lemniscate(n_waypoints: int, a: float) -> np.ndarray:
    """Figure-eight (lemniscate of Gerono) of half-width a px: [a sin t, a sin t cos t], from the
    crossing at the origin, resampled by arc length."""
    t = np.linspace(0.0, 2.0 * np.pi, 4000, endpoint=False)
    return resample(np.stack([a * np.sin(t), a * np.sin(t) * np.cos(t)], axis=1), _check_n(n_waypoints))


def rose(n_waypoints: int, petals: int, radius: float, inner: float) -> np.ndarray:
    """A rose of `petals` lobes, r(t) = radius (inner + (1 - inner) (1 + cos(petals t)) / 2): the
    lobes reach `radius` px and the valleys `inner` radius (0-1), which keeps the curve off the
    origin so that it stays pushable; counter-clockwise, resampled by arc length."""
    if int(petals) != petals or petals < 2:
        raise ValueError(f"curve.petals={petals} is not allowed: need an integer >= 2")
    if not 0.0 < inner < 1.0:
        raise ValueError(f"curve.inner={inner} is not allowed: must be in (0, 1)")
    t = np.linspace(0.0, 2.0 * np.pi, 6000, endpoint=False)
    r = radius * (inner + (1.0 - inner) * 0.5 * (1.0 + np.cos(petals * t)))
    return resample(np.stack([r * np.cos(t), r * np.sin(t)], axis=1), _check_n(n_waypoints))


def rounded_polygon(n_waypoints: int, sides: int, radius: float, corner_radius: float) -> np.ndarray:
    """Regular polygon of `sides` with circumradius `radius` px and corners rounded to
    `corner_radius` px, counter-clockwise, resampled by arc length."""
    if int(sides) != sides or sides < 3:
        raise ValueError(f"curve.sides={sides} is not allowed: need an integer >= 3")
    half = np.pi / sides
    inradius = radius * np.cos(half)
    if not 0.0 <= corner_radius < inradius:
        raise ValueError(f"curve.corner_radius={corner_radius} is not allowed: must be in [0, {inradius:.1f}) px "
                         f"(the inradius of this polygon)")
    # the rounded polygon is the inner parallel polygon offset outward by corner_radius
    core = (inradius - corner_radius) / np.cos(half)
    pts = []
    for k in range(sides):
        c = core * np.array((np.cos(2 * half * k - np.pi / 2), np.sin(2 * half * k - np.pi / 2)))
        start, stop = 2 * half * k - np.pi / 2 - half, 2 * half * k - np.pi / 2 + half
        for th in np.linspace(start, stop, 200, endpoint=False):
            pts.append(c + corner_radius * np.array((np.cos(th), np.sin(th))))
    return resample(np.array(pts), _check_n(n_waypoints))


def resample(points: np.ndarray, n: int, closed: bool = True) -> np.ndarray:
    """n points equally spaced by arc length along the polyline `points` (closed: back to the first)."""
    pts = np.asarray(points, dtype=float)
    ring = np.vstack([pts, pts[:1]]) if closed else pts
    seg = np.hypot(*np.diff(ring, axis=0).T)
    cum = np.concatenate([[0.0], np.cumsum(seg)])
    s = np.linspace(0.0, cum[-1], n, endpoint=not closed)
    return np.stack([np.interp(s, cum, ring[:, 0]), np.interp(s, cum, ring[:, 1])], axis=1)


MAX_FILE_BYTES = 50_000_000


def from_file(path: str, *, n_waypoints: int, units: str, closed: bool, centre: bool,
              fit: float | None) -> np.ndarray:
    """A curve from a CSV (columns x, y, with or without a header) or a .npy (N, 2) file.

    Args:
        path: the file; units: "px" or "um" (converted at 0.345 um/px).
        n_waypoints: resampled to this many waypoints, equally spaced by arc length.
        closed: the curve returns to its first point; an open curve ends at its last (the task then
            succeeds when the last waypoint is reached).
        centre: move the curve's bounding-box centre to the origin.
        fit: scale the curve so that its larger bounding-box half-size is this many px.
    Raises one-line ValueErrors naming the file and what is wrong.
    """
    from pathlib import Path

    where = f"curve.path={str(path)!r}"
    p = Path(path)
    if p.is_dir():
        raise ValueError(f"{where} is not allowed: it is a directory, not a curve file (.csv or .npy)")
    if not p.exists():
        raise ValueError(f"{where} is not allowed: no such file")
    if not p.is_file():
        raise ValueError(f"{where} is not allowed: it is not a regular file (a device, a pipe or a socket)")
    if units not in ("px", "um"):
        raise ValueError(f"curve.units={units!r} is not allowed: must be px or um")
    if p.stat().st_size > MAX_FILE_BYTES:  # parsed whole, several times: bounded before it is read
        raise ValueError(f"{where} is not allowed: {p.stat().st_size / 1e6:.0f} MB, over the {MAX_FILE_BYTES / 1e6:.0f} MB "
                         f"a curve file may be (it is resampled to curve.n_waypoints points anyway)")
    pts = _read_points(p, where)
    if pts.ndim != 2 or pts.shape[1] != 2:
        # a third column could be anything (z, time, an index): which two are x, y is not guessed
        raise ValueError(f"{where} is not allowed: need two columns x, y, exactly (or a header naming x and y) "
                         f"(got shape {pts.shape})")
    if not np.isfinite(pts).all():
        raise ValueError(f"{where} is not allowed: it holds NaN or infinite values")
    distinct = np.unique(pts, axis=0)
    if len(distinct) < 3:
        raise ValueError(f"{where} is not allowed: fewer than 3 distinct points ({len(distinct)})")
    if units == "um":
        pts = pts / UM_PER_PX
    if centre:
        pts = pts - (pts.min(axis=0) + pts.max(axis=0)) / 2.0
    if fit is not None:
        half = float(np.max(pts.max(axis=0) - pts.min(axis=0))) / 2.0
        scaled = pts * (fit / half) if half > 0 else np.full_like(pts, np.inf)
        if not np.isfinite(scaled).all() or not np.isfinite(fit / half if half > 0 else np.inf):
            raise ValueError(f"{where} is not allowed with curve.fit={fit:g}: it is {half:.3g} px across (half-size), too "
                             "small to be scaled to that size in floating point")
        pts = scaled
    keep = np.concatenate([[True], np.hypot(*np.diff(pts, axis=0).T) > 0])  # repeated points add no length
    pts = pts[keep]
    if closed and len(pts) > 1 and np.array_equal(pts[0], pts[-1]):
        pts = pts[:-1]  # a closed file may repeat its first point at the end
    ring = np.vstack([pts, pts[:1]]) if closed else pts
    length = float(np.hypot(*np.diff(ring, axis=0).T).sum())
    if length <= 0.0:
        raise ValueError(f"{where} is not allowed: zero length")
    return resample(pts, _check_n(n_waypoints), closed=closed)


def _read_points(p, where: str) -> np.ndarray:
    """The (N, k) float array of a .npy or a CSV file (a header naming x and y picks those columns);
    a one-line ValueError naming `where` for a file that is unreadable or not plain numbers."""
    try:
        if p.suffix == ".npy":
            pts = np.load(p, allow_pickle=False)
        else:
            import pandas as pd

            raw = pd.read_csv(p, header=None, comment="#", skipinitialspace=True)
            if not raw.empty and not _is_number(raw.iloc[0, 0]):
                raw = pd.read_csv(p, comment="#", skipinitialspace=True)
                raw.columns = [str(c).strip().lower() for c in raw.columns]
                if {"x", "y"} <= set(raw.columns):
                    raw = raw[["x", "y"]]
            pts = raw.apply(pd.to_numeric, errors="raise").to_numpy(dtype=float)
    except (ValueError, OSError, UnicodeDecodeError) as e:
        first = str(e).strip().splitlines()[0] if str(e).strip() else type(e).__name__
        raise ValueError(f"{where} is not allowed: unreadable or non-numeric rows ({first[:100]})") from None
    try:
        pts = np.asarray(pts, dtype=float)
    except (TypeError, ValueError):  # a structured or object array
        raise ValueError(f"{where} is not allowed: its array is not plain numbers (dtype {getattr(pts, 'dtype', '?')}); "
                         "save an (N, 2) float array") from None
    return pts


def _is_number(v) -> bool:
    try:
        float(v)
        return True
    except (TypeError, ValueError):
        return False
