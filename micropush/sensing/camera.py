"""Camera sensing (`sensing=camera`): each control step is one frame, rendered as a brightfield
microscope image (`micropush.sensing.render`) and read by the tracker (`micropush.sensing.tracker`).

The frame shows the scene `latency` frames ago (the camera-to-controller delay), blurred over the
exposure; a frame is lost with probability `drop`. The tracker reads only the crops it needs, which
the microscope renders alone (the same pixels as the whole frame's); the controller sees the
tracker's estimate predicted `latency` frames ahead at constant velocity, and its velocity; with
`predict`, the estimate at the frame's capture, which the delay predictor
(`micropush.sensing.predictor`) carries ahead over the commands in flight. Units: px, s, px/s.
"""

from __future__ import annotations

from collections import deque

import numpy as np

from micropush.sensing.render import Microscope
from micropush.sensing.state import Seen
from micropush.sensing.tracker import LOCATORS, Tracker, frame_region


class CameraSensing:
    """Frames -> tracker -> filter.

    Args:
        microscope: the camera and optics (`Microscope`).
        frame_rate: frames per second (Hz); the control step is the frame interval (the build sets
            the plant's dt from it).
        latency: frames between exposure and the controller's view.
        drop: probability that a frame is lost.
        save_frames: keep every rendered frame in `frames` (to save them; costs a whole-frame
            render each step).
        predict: report the estimate at capture (`capture_lag` = latency frames old) for the
            plant's delay predictor; False: predicted `latency` frames at constant velocity here.
        predict_drift: the predictor's drift model ("none", "measured"; `micropush.build.build_predictor`).
        observe_drift, observer_tau: the plant's drift observer (`micropush.build.build_observer`).
        Others: the tracker's (`Tracker`): locator, crop, robot_depth, cell_depth, search_after,
            accel_sigma, meas_sigma.
    """

    def __init__(self, microscope: Microscope, *, frame_rate: float, latency: int, drop: float,
                 locator: str, crop: int, robot_depth: float, cell_depth: float,
                 search_after: int, accel_sigma: float, meas_sigma: float,
                 save_frames: bool, predict: bool, predict_drift: str, observe_drift: bool,
                 observer_tau: float):
        self.microscope = microscope
        self.frame_rate, self.latency, self.drop = float(frame_rate), int(latency), float(drop)
        self.tracking = {"locator": locator, "crop": int(crop), "robot_depth": float(robot_depth),
                         "cell_depth": float(cell_depth), "search_after": int(search_after),
                         "accel_sigma": float(accel_sigma), "meas_sigma": float(meas_sigma)}
        if locator not in LOCATORS:
            raise ValueError(f"sensing.locator={locator!r} is not allowed: use one of {', '.join(LOCATORS)}")
        self.save_frames = bool(save_frames)
        self.predict = bool(predict)  # predict_drift, observe_drift, observer_tau: the plant's (micropush.build)
        self.capture_lag = self.latency if self.predict else 0  # frames between what it reports and now
        self.frames: list[np.ndarray] = []
        self.tracker: Tracker | None = None

    def reset(self, rng: np.random.Generator, plant) -> None:
        """Start the episode: the microscope's noise and the drop draws from `rng`; `plant` gives
        the frame interval (its dt) and the radii."""
        render_rng, self._rng = rng.spawn(2)
        self.microscope.reset(render_rng)
        self.dt = float(plant.dt)
        self.a_r, self.a_c = float(plant.robot_radius), float(plant.cell_radius)
        self.tracker = Tracker(self.microscope, self.a_r, self.a_c, self.dt, exposure=self.microscope.exposure,
                               **self.tracking)
        self._history: deque = deque(maxlen=self.latency + 2)
        self.frames = []
        self.frame_count = 0
        self._errors: dict[str, list[float]] = {"robot": [], "cell": []}
        self._missed = {"robot": 0, "cell": 0}

    def measure(self, rx: float, ry: float, cx: float, cy: float, first: bool = False) -> Seen:
        """This step's frame of the true positions (px) and what the tracker makes of it."""
        self._history.append(((rx, ry), (cx, cy)))
        # the frame exposed `latency` frames ago (the first frame until there is one that old)
        k = max(0, len(self._history) - 1 - self.latency)
        scene = self._scene(self._history[k], self._history[max(0, k - 1)])
        ms = self.microscope
        params = ms.frame_params(self.frame_count * self.dt)
        self.frame_count += 1
        dropped = bool(self._rng.random() < self.drop) and not first
        frame = ms.render(scene, params) if (self.save_frames or first) else None
        if self.save_frames:
            self.frames.append(frame)
        if first:
            ok = self.tracker.start(frame)
        elif dropped:
            ok = self.tracker.step(None, None)
        elif frame is not None:
            ok = self.tracker.step(frame_region(frame), lambda: frame)
        else:
            ok = self.tracker.step(lambda box: ms.render(scene, params, box), lambda: ms.render(scene, params))
        p_r, v_r, p_c, v_c = self.tracker.estimate(self.latency)
        # the tracker's estimate carried to now at constant velocity against what is true now
        # (the tracking account, whichever estimate the controller is given)
        self._errors["robot"].append(((p_r[0] - rx) ** 2 + (p_r[1] - ry) ** 2) ** 0.5)
        self._errors["cell"].append(((p_c[0] - cx) ** 2 + (p_c[1] - cy) ** 2) ** 0.5)
        if self.predict:
            p_r, v_r, p_c, v_c = self.tracker.estimate(0)
        self._missed["robot"] += not ok["robot"]
        self._missed["cell"] += not ok["cell"]
        return Seen((float(p_r[0]), float(p_r[1])), (float(p_c[0]), float(p_c[1])),
                    [float(v_r[0]), float(v_r[1])], [float(v_c[0]), float(v_c[1])], ok["robot"], ok["cell"])

    def episode_stats(self) -> dict:
        """The episode's tracking account, seen against true at the same instant (px): median, p95
        and max error of each object, and the share of frames it was missed in."""
        out = {}
        for name, e in self._errors.items():
            e = np.asarray(e) if e else np.full(1, np.nan)
            out[f"track_{name}_median"] = float(np.median(e))
            out[f"track_{name}_p95"] = float(np.percentile(e, 95))
            out[f"track_{name}_max"] = float(e.max())
            out[f"miss_{name}"] = self._missed[name] / max(1, self.frame_count)
        return out

    def _scene(self, now, before) -> dict:
        """True positions over the exposure (its end is the frame's time)."""
        f = min(1.0, self.microscope.exposure / self.dt)
        n = self.microscope.blur_samples
        s = np.linspace(0.0, 1.0, n) if n > 1 else np.zeros(1)

        def path(p, q):
            return [(p[0] - si * f * (p[0] - q[0]), p[1] - si * f * (p[1] - q[1])) for si in s]

        return {"robot": path(now[0], before[0]), "cell": path(now[1], before[1]),
                "robot_radius": self.a_r, "cell_radius": self.a_c}
