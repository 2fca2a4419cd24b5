"""Brightfield microscope frames of the scene: what the rig's camera records.

A frame is a pure function of the scene (true positions over the exposure), the frame's
illumination and the episode's noise field, evaluated per pixel, so any region of it can be
rendered on its own and equals the same region of the whole frame: the tracker renders only the
crops it reads (about 0.1 ms a frame), a full-frame search or `--save-frames` the whole frame.

Image formation (intensities as fractions of full scale, then digitised):
    I = B(x, y, t) (1 - c_r D_r) (1 - c_c D_c - c_ring R_c)
B: the background level with vignetting (a radial fall-off) and a slow sinusoidal illumination
drift; D_r, D_c: a disc of the object's radius convolved with the Gaussian PSF (erfc edge),
averaged over the motion during the exposure (motion blur); R_c: the cell's dark ring (a Gaussian
band at its rim, as a cell's membrane shows in brightfield). Noise: shot noise (Poisson, as a
Gaussian of variance DN / gain) and read noise, from a noise field drawn once per episode and
offset at random each frame. Pixel (row i, column j) is centred on the simulator point
x = (j - (W - 1) / 2) / s, y = ((H - 1) / 2 - i) / s, s = UM_PER_PX / px_size image px per simulator
px (s = 1 at the rig's 0.345 um).
"""

from __future__ import annotations

import math

import numpy as np
from scipy.special import erfc

from micropush.units import UM_PER_PX  # the simulator's px (docs/model.md)

SQRT2 = math.sqrt(2.0)


class FieldOfView:
    """The camera's frame and the simulator's: pixel (row i, column j) is centred on x = (j - x0) / s,
    y = (y0 - i) / s, with x0 = (W - 1) / 2, y0 = (H - 1) / 2 and s = UM_PER_PX / px_size image px
    per simulator px.

    Args:
        width, height: field of view (image px); px_size: um per image px.
    """

    def __init__(self, width: int, height: int, px_size: float):
        self.width, self.height, self.px_size = int(width), int(height), float(px_size)
        self.scale = UM_PER_PX / self.px_size
        self.x0, self.y0 = (self.width - 1) / 2.0, (self.height - 1) / 2.0

    def to_image(self, x: float, y: float) -> tuple[float, float]:
        """Simulator (x, y) px to image (column, row) px."""
        return x * self.scale + self.x0, self.y0 - y * self.scale

    def to_sim(self, col: float, row: float) -> tuple[float, float]:
        """Image (column, row) px to simulator (x, y) px."""
        return (col - self.x0) / self.scale, (self.y0 - row) / self.scale


class Microscope(FieldOfView):
    """The camera and optics.

    Args:
        width, height: field of view (image px).
        px_size: um per image px (the rig's 0.345: one image px per simulator px).
        bit_depth: 8 or 12 (the frame's dtype is uint8 or uint16).
        background: the background level (fraction of full scale).
        vignetting: relative fall-off of the background at the field's corners.
        drift: relative amplitude of the illumination drift; drift_period: its period (s).
        psf_sigma: Gaussian point-spread sigma (px).
        exposure: exposure time (s); the motion during it blurs the objects.
        robot_contrast: absorbance of the robot disc (a dark sphere: most light is lost).
        cell_contrast, ring_contrast, ring_width: the cell's faint body, its dark rim, the rim's
            sigma (px).
        full_well: electrons at full scale (shot noise: DN / gain, gain = full scale / full_well).
        read_noise: read noise (DN).
        blur_samples: positions averaged over the exposure.
    """

    def __init__(self, *, width: int, height: int, px_size: float, bit_depth: int, background: float,
                 vignetting: float, drift: float, drift_period: float, psf_sigma: float,
                 exposure: float, robot_contrast: float, cell_contrast: float,
                 ring_contrast: float, ring_width: float, full_well: float,
                 read_noise: float, blur_samples: int):
        if bit_depth not in (8, 12):
            raise ValueError(f"sensing.bit_depth={bit_depth!r} is not allowed: use 8 or 12")
        super().__init__(width, height, px_size)
        self.bit_depth = int(bit_depth)
        self.full_scale = float(2 ** self.bit_depth - 1)
        self.dtype = np.uint8 if self.bit_depth == 8 else np.uint16
        self.background, self.vignetting = float(background), float(vignetting)
        self.drift, self.drift_period = float(drift), float(drift_period)
        self.psf_sigma, self.exposure = float(psf_sigma), float(exposure)
        self.robot_contrast, self.cell_contrast = float(robot_contrast), float(cell_contrast)
        self.ring_contrast, self.ring_width = float(ring_contrast), float(ring_width)
        self.full_well, self.read_noise = float(full_well), float(read_noise)
        self.blur_samples = max(1, int(blur_samples))
        self._noise: np.ndarray | None = None
        self._phase = 0.0
        self._patches_of = self._scene_of = None
        self._patches: dict = {}

    # ------------------------------------------------------------------ episode
    def reset(self, rng: np.random.Generator) -> None:
        """Draw the episode's noise field (twice the frame, offset per frame) and drift phase."""
        self._noise = rng.standard_normal((2 * self.height, 2 * self.width), dtype=np.float32)
        self._phase = float(rng.uniform(0.0, 2.0 * math.pi))
        self._rng = rng

    def frame_params(self, t: float) -> tuple[int, int, float]:
        """The next frame's noise offset (rows, columns) and illumination factor at time t (s);
        drawn once per frame, before any region of it is rendered."""
        oy = int(self._rng.integers(self.height))
        ox = int(self._rng.integers(self.width))
        gain = 1.0 + self.drift * math.sin(2.0 * math.pi * t / self.drift_period + self._phase)
        return oy, ox, gain

    # ------------------------------------------------------------------ rendering
    def render(self, scene: dict, params: tuple[int, int, float], region: tuple[int, int, int, int] | None = None,
               ) -> np.ndarray:
        """The frame, or its region (row0, row1, col0, col1; clipped to the field), as integers.

        Args:
            scene: {"robot": [(x, y), ...], "cell": [(x, y), ...]} true positions (simulator px) over
                the exposure (the blur samples), and "robot_radius", "cell_radius" (simulator px).
            params: `frame_params` of this frame.
        """
        r0, r1, c0, c1 = (0, self.height, 0, self.width) if region is None else region
        r0, c0 = max(0, r0), max(0, c0)
        r1, c1 = min(self.height, r1), min(self.width, c1)
        if r1 <= r0 or c1 <= c0:
            return np.zeros((0, 0), dtype=self.dtype)
        oy, ox, gain = params
        rows = np.arange(r0, r1, dtype=np.float32)[:, None]
        cols = np.arange(c0, c1, dtype=np.float32)[None, :]
        # vignetting: a quadratic fall-off to the corners
        rr = ((cols - self.x0) ** 2 + (rows - self.y0) ** 2) / (self.x0 ** 2 + self.y0 ** 2)
        img = (self.background * gain) * (1.0 - self.vignetting * rr)
        # each object's transmission patch is made once per frame, whatever regions are asked for
        if self._patches_of is not params or self._scene_of is not scene:
            self._patches_of, self._scene_of, self._patches = params, scene, {}
        for name, contrast, ring in (("robot", self.robot_contrast, 0.0), ("cell", self.cell_contrast, self.ring_contrast)):
            if name not in self._patches:
                self._patches[name] = self._object(scene[name], scene[f"{name}_radius"], contrast, ring)
            b0, a0, patch = self._patches[name]
            y0, y1 = max(r0, b0), min(r1, b0 + patch.shape[0])
            x0, x1 = max(c0, a0), min(c1, a0 + patch.shape[1])
            if y1 > y0 and x1 > x0:
                img[y0 - r0:y1 - r0, x0 - c0:x1 - c0] *= patch[y0 - b0:y1 - b0, x0 - a0:x1 - a0]
        dn = img * self.full_scale
        sigma = np.sqrt(dn * (self.full_scale / self.full_well) + self.read_noise ** 2)
        dn = dn + sigma * self._noise[oy + r0:oy + r1, ox + c0:ox + c1]
        return np.clip(np.rint(dn), 0, self.full_scale).astype(self.dtype)

    def _object(self, path, radius: float, contrast: float, ring: float) -> tuple[int, int, np.ndarray]:
        """(row0, col0, transmission) of one object over its bounding box in the field: 1 - contrast
        * disc - ring * rim, averaged over its positions during the exposure."""
        radius = radius * self.scale
        reach = radius + 4.0 * max(self.psf_sigma, self.ring_width) + 1.0
        pos = [self.to_image(x, y) for x, y in path]
        xs = [c for c, _ in pos]
        ys = [r for _, r in pos]
        b0, b1 = max(0, int(math.floor(min(ys) - reach))), min(self.height, int(math.ceil(max(ys) + reach)) + 1)
        a0, a1 = max(0, int(math.floor(min(xs) - reach))), min(self.width, int(math.ceil(max(xs) + reach)) + 1)
        if b1 <= b0 or a1 <= a0:
            return 0, 0, np.ones((0, 0), dtype=np.float32)
        table, step = self._profile(radius, contrast, ring, reach)
        rows = np.arange(b0, b1, dtype=np.float32)[:, None]
        cols = np.arange(a0, a1, dtype=np.float32)[None, :]
        absorb = np.zeros((b1 - b0, a1 - a0), dtype=np.float32)
        last = len(table) - 1
        for cx, cy in pos:
            d = np.sqrt((cols - np.float32(cx)) ** 2 + (rows - np.float32(cy)) ** 2)
            absorb += table[np.minimum((d * (1.0 / step)).astype(np.int32), last)]
        return b0, a0, 1.0 - absorb * (1.0 / len(pos))

    def _profile(self, radius: float, contrast: float, ring: float, reach: float) -> tuple[np.ndarray, float]:
        """The radial absorbance profile of a blurred disc (and rim), tabulated at 1/200 px from the
        centre to beyond its reach (cached per object): contrast erfc((d - a) / (sqrt 2 sigma)) / 2
        + ring exp(-(d - a)^2 / (2 (w^2 + sigma^2)))."""
        key = (radius, contrast, ring)
        cache = self.__dict__.setdefault("_profiles", {})
        if key not in cache:
            step = 1.0 / 200.0
            d = (np.arange(int((reach * 1.5 + 2) / step)) + 0.5) * step
            a = contrast * 0.5 * erfc((d - radius) / (SQRT2 * self.psf_sigma))
            if ring:
                a = a + ring * np.exp(-(d - radius) ** 2 / (2.0 * (self.ring_width ** 2 + self.psf_sigma ** 2)))
            a[-1] = 0.0  # beyond the reach: nothing
            cache[key] = (a.astype(np.float32), step)
        return cache[key]
