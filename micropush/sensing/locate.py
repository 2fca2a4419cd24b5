"""Locating dark objects in greyscale frames: each a function on plain arrays (trackpy's style).

Two locators, one contract (a crop and what is known of the object -> its centre in the crop's
(column, row) px, or None):
- `centroid_cv`: the rig's method made sub-pixel: threshold below the local background (OpenCV),
  the connected component nearest the crop's centre, then the centroid of that component weighted
  by how far each pixel lies below the threshold (cv2.moments): a symmetric weight, so a symmetric
  blurred disc gives its centre to a few hundredths of a px. About 0.1 ms on a 48 px crop.
- `locate_trackpy`: trackpy.locate (band-pass, local maxima, iterative centroid refinement) on the
  inverted crop, with its static-error estimate. Several ms a call; more robust to clutter.
`exclude` masks pixels that belong to another object (the robot, when the cell is located in
contact), as the rig subtracts the robot's mask from the cell's. `search_frame` finds every
candidate in a whole frame (an object lost by its crop).
"""

from __future__ import annotations

import cv2
import numpy as np


def background_level(crop: np.ndarray) -> float:
    """The local background (DN): the median of the crop's border, where an object rarely is."""
    border = np.concatenate((crop[0], crop[-1], crop[1:-1, 0], crop[1:-1, -1]))
    return float(np.median(border))


def centroid_cv(crop: np.ndarray, depth: float, area: float, exclude: np.ndarray | None = None,
                grow: int = 1, background: float | None = None) -> tuple[float, float, float] | None:
    """The object nearest the crop's centre, by threshold and weighted moments.

    Args:
        crop: greyscale pixels (DN).
        depth: threshold as a fraction of the background: a pixel darker than (1 - depth) * background
            is the object's.
        area: the object's expected area (px^2); a component under a quarter of it is noise.
        exclude: a boolean mask of pixels that are another object's (never counted).
        grow: px the component is dilated by before the weighted centroid (pixels at the threshold).
        background: the background level (DN); None: `background_level(crop)`.

    Returns:
        (column, row, area found in px^2) in crop px, or None when nothing of the size is there.
    """
    img = crop.astype(np.float32)
    bg = background_level(crop) if background is None else float(background)
    level = (1.0 - depth) * bg
    mask = (img < level).astype(np.uint8)
    if exclude is not None:
        mask[exclude] = 0
    n, labels, stats, cents = cv2.connectedComponentsWithStats(mask, connectivity=8)
    if n <= 1:
        return None
    h, w = crop.shape
    big = [i for i in range(1, n) if stats[i, cv2.CC_STAT_AREA] >= 0.25 * area]
    if not big:
        return None
    centre = np.array(((w - 1) / 2.0, (h - 1) / 2.0))
    k = min(big, key=lambda i: float(np.hypot(*(cents[i] - centre))))
    comp = (labels == k).astype(np.uint8)
    if grow > 0:
        comp = cv2.dilate(comp, np.ones((2 * grow + 1, 2 * grow + 1), np.uint8))
    if exclude is not None:
        comp[exclude] = 0
    weight = np.clip(level - img, 0.0, None) * comp
    m = cv2.moments(weight, binaryImage=False)
    if m["m00"] <= 0:
        return None
    return m["m10"] / m["m00"], m["m01"] / m["m00"], float(stats[k, cv2.CC_STAT_AREA])


def locate_trackpy(crop: np.ndarray, diameter: int, exclude: np.ndarray | None = None,
                   minmass: float | None = None) -> tuple[float, float, float] | None:
    """trackpy.locate of the dark feature nearest the crop's centre.

    Args:
        crop: greyscale pixels (DN).
        diameter: trackpy's feature diameter (px, odd, a little larger than the object).
        exclude: pixels set to the background before locating (another object's).
        minmass: trackpy's minmass (None: a tenth of the brightest feature's).

    Returns:
        (column, row, ep): crop px and trackpy's static-error estimate (px), or None.
    """
    import trackpy

    trackpy.quiet()  # its per-call logging and margin warnings are not ours to print

    img = crop.astype(np.float32)
    if exclude is not None:
        img = img.copy()
        img[exclude] = background_level(crop)
    inverted = img.max() - img
    d = int(diameter) | 1
    f = trackpy.locate(inverted, d, invert=False, minmass=minmass or 0.0, characterize=True, engine="python")
    if f.empty:
        return None
    if minmass is None:
        f = f[f["mass"] >= 0.1 * f["mass"].max()]
    h, w = crop.shape
    dist = np.hypot(f["x"].to_numpy() - (w - 1) / 2.0, f["y"].to_numpy() - (h - 1) / 2.0)
    row = f.iloc[int(np.argmin(dist))]
    ep = float(row["ep"]) if np.isfinite(row.get("ep", np.nan)) else 0.1
    return float(row["x"]), float(row["y"]), ep


def search_frame(frame: np.ndarray, depth: float, area: float) -> list[tuple[float, float, float]]:
    """Every component of a whole frame darker than (1 - depth) x the frame's median and of at least
    a quarter of `area` (px^2): (column, row, area) each, for an object its crop lost."""
    img = frame.astype(np.float32)
    # the background varies over the field (vignetting): compare with a smoothed copy
    bg = cv2.blur(img, (61, 61))
    mask = (img < (1.0 - depth) * bg).astype(np.uint8)
    n, _, stats, cents = cv2.connectedComponentsWithStats(mask, connectivity=8)
    return [(float(cents[i][0]), float(cents[i][1]), float(stats[i, cv2.CC_STAT_AREA]))
            for i in range(1, n) if stats[i, cv2.CC_STAT_AREA] >= 0.25 * area]


def disc_mask(shape: tuple[int, int], col: float, row: float, radius: float) -> np.ndarray:
    """Boolean mask of the pixels within `radius` px of (col, row) in an array of `shape`."""
    rows = np.arange(shape[0])[:, None]
    cols = np.arange(shape[1])[None, :]
    return (cols - col) ** 2 + (rows - row) ** 2 <= radius * radius


def circle_cv(crop: np.ndarray, depth: float, area: float, exclude: np.ndarray, background: float | None = None,
              ) -> tuple[float, float, float] | None:
    """The centre of a round object part of which another hides: a least-squares circle (Kasa's
    algebraic fit) through the outline of its thresholded component, the outline pixels next to
    the `exclude` mask left out, so the hidden arc neither counts nor pulls the centre.

    Returns (column, row, radius found) in crop px, or None.
    """
    img = crop.astype(np.float32)
    bg = background_level(crop) if background is None else float(background)
    mask = (img < (1.0 - depth) * bg).astype(np.uint8)
    mask[exclude] = 0
    n, labels, stats, cents = cv2.connectedComponentsWithStats(mask, connectivity=8)
    big = [i for i in range(1, n) if stats[i, cv2.CC_STAT_AREA] >= 0.25 * area]
    if not big:
        return None
    h, w = crop.shape
    k = max(big, key=lambda i: stats[i, cv2.CC_STAT_AREA])
    comp = (labels == k).astype(np.uint8)
    comp = cv2.morphologyEx(comp, cv2.MORPH_CLOSE, np.ones((3, 3), np.uint8))
    contours, _ = cv2.findContours(comp, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE)
    if not contours:
        return None
    pts = max(contours, key=len)[:, 0, :].astype(np.float64)
    near = cv2.dilate(exclude.astype(np.uint8), np.ones((5, 5), np.uint8)).astype(bool)
    edge = np.zeros((h, w), bool)
    edge[0, :] = edge[-1, :] = edge[:, 0] = edge[:, -1] = True
    keep = ~(near | edge)[pts[:, 1].astype(int), pts[:, 0].astype(int)]
    pts = pts[keep]
    if len(pts) < 12:
        return None
    # Kasa: x^2 + y^2 + D x + E y + F = 0 in least squares, by its 3x3 normal equations (centred
    # on the points' mean, which keeps them well conditioned)
    x, y = pts[:, 0], pts[:, 1]
    mx, my = float(x.mean()), float(y.mean())
    u, v = x - mx, y - my
    w = u * u + v * v
    Suu, Svv, Suv = float(u @ u), float(v @ v), float(u @ v)
    Suw, Svw = float(u @ w), float(v @ w)
    det = Suu * Svv - Suv * Suv
    if not abs(det) > 1e-9:
        return None
    # the centre (a, b) in centred coordinates solves [[Suu, Suv], [Suv, Svv]] (a, b) = (Suw, Svw) / 2
    a = 0.5 * (Suw * Svv - Svw * Suv) / det
    b = 0.5 * (Svw * Suu - Suw * Suv) / det
    cx, cy = a + mx, b + my
    r2 = a * a + b * b + float(w.mean())
    if not r2 > 0:
        return None
    return float(cx), float(cy), float(np.sqrt(r2))
