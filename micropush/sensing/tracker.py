"""The tracker: the robot and the cell located frame by frame, each in a crop around its filter's
prediction, as the rig tracks them (trackpy's locate -> refine -> link). Shared by the camera in
the loop (`micropush.sensing.camera`) and by `python -m micropush.track` on recorded frames.

Per frame:
1. each object is located in a crop centred on its prediction: the robot by a dark threshold
   (`robot_depth`) the cell never reaches, the cell by a faint one (`cell_depth`); apart, by the
   weighted centroid of the component (or trackpy.locate); close, by a circle through the object's
   outline with the other's disc masked out (the rig subtracts the robot's mask; the circle is not
   pulled by the arc the other hides), so identities and centres hold through contact;
2. an object missed for `search_after` frames is searched for in the whole frame;
3. a constant-velocity Kalman filter per object fuses the location (half an exposure late: a
   blurred image shows the mean position over the exposure) or bridges the miss, and predicts
   ahead across a known latency.
Positions in and out are simulator px (x right, y up); crops are image px.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from micropush.sensing.estimator import ConstantVelocityKalman
from micropush.sensing.locate import centroid_cv, circle_cv, disc_mask, locate_trackpy, search_frame

LOCATORS = ("opencv", "trackpy")
Region = Callable[[tuple[int, int, int, int]], np.ndarray]  # (row0, row1, col0, col1) -> pixels, clipped


def min_crop(cell_radius: float, psf_sigma: float = 1.2) -> float:
    """The smallest crop side (image px) that holds the blurred cell (its radius and PSF sigma in
    image px) with a margin for the background estimate at its border."""
    return 2.0 * (cell_radius + 3.0 * psf_sigma) + 4.0


class Tracker:
    """Two objects, one frame at a time.

    Args:
        fov: the field of view (`to_image`, `to_sim`, `scale`: image px per simulator px).
        robot_radius, cell_radius: a_r, a_c (simulator px).
        dt: frame interval (s).
        exposure: exposure time (s; the motion blur's lag is half of it).
        locator: "opencv" or "trackpy" (objects apart; in contact both use the circle fit).
        crop: crop side (image px).
        robot_depth, cell_depth: thresholds as fractions below the local background.
        search_after: missed frames before a whole-frame search.
        accel_sigma: the filters' white acceleration (px/s^2); meas_sigma: their measurement noise (px).
    """

    def __init__(self, fov, robot_radius: float, cell_radius: float, dt: float, *, exposure: float,
                 locator: str, crop: int, robot_depth: float, cell_depth: float,
                 search_after: int, accel_sigma: float, meas_sigma: float):
        if locator not in LOCATORS:
            raise ValueError(f"sensing.locator={locator!r} is not allowed: use one of {', '.join(LOCATORS)}")
        self.fov, self.dt, self.exposure = fov, float(dt), float(exposure)
        self.locator, self.crop = locator, int(crop)
        self.robot_depth, self.cell_depth = float(robot_depth), float(cell_depth)
        self.search_after = int(search_after)
        self.meas_sigma = float(meas_sigma)
        sc = fov.scale
        self.img_r, self.img_c = float(robot_radius) * sc, float(cell_radius) * sc
        self.area_r, self.area_c = math.pi * self.img_r ** 2, math.pi * self.img_c ** 2
        self._kf = {"robot": ConstantVelocityKalman(self.dt, accel_sigma, meas_sigma),
                    "cell": ConstantVelocityKalman(self.dt, accel_sigma, meas_sigma)}
        self._misses = {"robot": 0, "cell": 0}
        # this frame's measurement of each object (simulator px, what its filter was given), None
        # where it was missed: what a rig's tracker would send a served controller
        self.measured: dict = {"robot": None, "cell": None}

    def start(self, frame: np.ndarray) -> dict:
        """Find both objects in a whole first frame, then refine them in crops; {name: found}.
        Raises ValueError (one line) if either is not there."""
        found = self._search_both(frame)
        for name in ("robot", "cell"):
            if found[name] is None:
                raise ValueError(f"the {name} is not in the first frame: check the field of view, the radii "
                                 "(px) and the contrasts (robot_depth, cell_depth)")
            self._kf[name].reset(found[name], pos_sigma=2.0)
        return self._track(lambda r: _clip(frame, r), lambda: frame)

    def step(self, region: Region | None, whole: Callable[[], np.ndarray] | None) -> dict:
        """The next frame: `region` gives its pixels in a box, `whole` the whole frame (for a
        search); None for a dropped frame, which the filters bridge. {name: detected}."""
        for kf in self._kf.values():
            kf.predict()
        if region is None:
            for name in self._misses:
                self._misses[name] += 1
            self.measured = {"robot": None, "cell": None}
            return {"robot": False, "cell": False}
        return self._track(region, whole)

    def estimate(self, ahead: int = 0) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """(robot position, robot velocity, cell position, cell velocity) predicted `ahead` frames
        past the last frame (px, px/s)."""
        p_r, v_r = self._kf["robot"].ahead(ahead)
        p_c, v_c = self._kf["cell"].ahead(ahead)
        return p_r, v_r, p_c, v_c

    def _track(self, region: Region, whole: Callable[[], np.ndarray] | None) -> dict:
        """Locate both objects in crops around their predictions; update their filters."""
        ms = self.fov
        ok = {}
        self.measured = {"robot": None, "cell": None}
        pred = {name: ms.to_image(*kf.x[:2]) for name, kf in self._kf.items()}
        near = math.hypot(pred["robot"][0] - pred["cell"][0], pred["robot"][1] - pred["cell"][1]) \
            < self.img_r + self.img_c + 8.0
        found = {}
        # the robot first, then the cell; when they are close each is the circle through its outline
        # away from the other's disc, so neither centre is pulled towards the other
        for name, other, pad in (("robot", "cell", 3.5), ("cell", "robot", 3.0)):
            other_at = found.get(other, pred[other])
            hit, c0, r0 = self._locate_in_crop(region, name, pred[name],
                                               (other_at, (self.img_c if other == "cell" else self.img_r) + pad) if near else None)
            if hit is not None:
                found[name] = (hit[0] + c0, hit[1] + r0)
                x, y = ms.to_sim(*found[name])
                # a blurred image shows the mean position over the exposure, half an exposure ago
                lag = 0.5 * min(self.exposure, self.dt)
                vx, vy = self._kf[name].x[2:]
                self.measured[name] = (x + vx * lag, y + vy * lag)
                self._kf[name].update(self.measured[name], hit[2] if self.locator == "trackpy" else None)
                self._misses[name] = 0
            else:
                self._misses[name] += 1
            ok[name] = hit is not None
        if max(self._misses.values()) >= self.search_after and whole is not None:
            found = self._search_both(whole())
            for name in ("robot", "cell"):
                if self._misses[name] >= self.search_after and found[name] is not None:
                    self._kf[name].reset(found[name], pos_sigma=self.meas_sigma)
                    self.measured[name] = tuple(found[name])
                    self._misses[name] = 0
                    ok[name] = True
        return ok

    def _locate_in_crop(self, region: Region, name, at, other):
        """One object's location in the crop centred on `at` (image px), with `other` = (its centre,
        radius) masked; (hit, col0, row0)."""
        half = self.crop // 2
        r0, c0 = int(round(at[1])) - half, int(round(at[0])) - half
        crop = region((r0, r0 + self.crop, c0, c0 + self.crop))
        r0, c0 = max(0, r0), max(0, c0)
        if crop.shape[0] < 8 or crop.shape[1] < 8:
            return None, c0, r0
        depth, area, size = (self.robot_depth, self.area_r, 2 * self.img_r) if name == "robot" else \
            (self.cell_depth, self.area_c, 2 * self.img_c)
        if other is None:
            return self._locate(crop, depth, area, None, size), c0, r0
        (oc, orow), radius = other
        # in contact each hides an arc of the other: a circle through the rest of its outline
        return circle_cv(crop, depth, area, disc_mask(crop.shape, oc - c0, orow - r0, radius)), c0, r0

    def _locate(self, crop, depth, area, exclude, size):
        if self.locator == "opencv":
            return centroid_cv(crop, depth, area, exclude)
        # trackpy's diameter must exceed the object by its blurred rim, or it locks onto the ring
        return locate_trackpy(crop, int(size) + 7, exclude)

    def _search_both(self, frame) -> dict:
        """Robot and cell in a whole frame: the robot is the dark component nearest its area, the
        cell the faint one nearest its area once the robot's disc is masked out."""
        ms = self.fov
        out = {"robot": None, "cell": None}
        dark = search_frame(frame, self.robot_depth, self.area_r)
        if dark:
            col, row, _ = min(dark, key=lambda c: abs(c[2] - self.area_r))
            out["robot"] = ms.to_sim(col, row)
            masked = frame.copy()
            masked[disc_mask(frame.shape, col, row, self.img_r + 2.5)] = np.median(frame)
        else:
            masked = frame
        faint = search_frame(masked, self.cell_depth, self.area_c)
        if faint:
            col, row, _ = min(faint, key=lambda c: abs(c[2] - self.area_c))
            out["cell"] = ms.to_sim(col, row)
        return out


def _clip(frame: np.ndarray, box: tuple[int, int, int, int]) -> np.ndarray:
    """frame[row0:row1, col0:col1], the box clipped to the frame."""
    r0, r1, c0, c1 = box
    return frame[max(0, r0):max(0, r1), max(0, c0):max(0, c1)]


def frame_region(frame: np.ndarray) -> Region:
    """The `Region` of a recorded frame."""
    return lambda box: _clip(frame, box)
