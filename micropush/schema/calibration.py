"""python -m micropush.calibrate: what is fitted, within which bounds, and how hard it looks."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, List, Optional

from omegaconf import MISSING, DictConfig

from micropush.schema.fields import ConfigError, _opt, _v

# every quantity a calibration can fit, declared once, with the scale its search runs on: "log" for
# a ratio or gain (its error is relative), "integer" for the latency (enumerated), else "linear".
# Each is a simulator key (its nominal value simulator.<name>) but flow_scale (nominal 1).
SCALES = {"gain_factor": "log", "tau_act": "log", "latency_steps": "integer", "mobility_ratio": "log",
          "flow_coupling_robot": "linear", "flow_coupling_cell": "linear", "mu_static": "linear", "mu_kinetic": "linear",
          "flow_scale": "log"}
FITTABLE = tuple(SCALES)
LOG_SCALE = tuple(name for name, scale in SCALES.items() if scale == "log")
CONTINUOUS_SIMULATOR_KEYS = tuple(n for n in FITTABLE if SCALES[n] != "integer" and n != "flow_scale")


@dataclass
class SearchSchema:
    # upper bounds: a population or a patience beyond them is no search a machine finishes
    delta: float = _v(gt=0, le=1e6, unit="px")
    generations: int = _v(ge=0, le=100000)
    probe_generations: int = _v(ge=0, le=100000)
    sigma0: float = _v(gt=0, le=1)
    population: Optional[int] = _opt(ge=2, le=10000)
    tol: float = _v(ge=0, le=1)
    patience: int = _v(ge=1, le=100000)
    bootstrap: int = _v(ge=0, le=100000)
    curvature_step: float = _v(gt=0, le=0.5)
    seed: int = _v(ge=0, le=2**32 - 1)


@dataclass
class ActuationSchema:
    latency_frames: List[int] = MISSING
    tau_points: int = _v(ge=1, le=200)
    trim_s: float = _v(ge=0, le=600, unit="s")
    min_step_s: float = _v(gt=0, le=3600, unit="s")
    stuck_factor: float = _v(gt=0, le=1000)

    @staticmethod
    def cross_check(node: DictConfig, key: str) -> None:
        b = list(node.latency_frames)
        if len(b) != 2 or not all(int(v) == v for v in b) or not 0 <= b[0] <= b[1] <= 60:
            raise ConfigError(f"{key}.latency_frames={b} is not allowed: [low, high], integers with 0 <= low <= high <= 60")


@dataclass
class CalibrationSchema:
    bounds: Any = MISSING      # {name: [low, high]} for every name of FITTABLE
    horizon: int = _v(ge=1, le=10000, unit="frames")
    stride: int = _v(ge=1, le=10000, unit="frames")
    samples: int = _v(ge=0, le=1000)
    actuation: ActuationSchema = field(default_factory=ActuationSchema)
    search: SearchSchema = field(default_factory=SearchSchema)

    @staticmethod
    def cross_check(node: DictConfig, key: str) -> None:
        for name in node.bounds:
            if name not in FITTABLE:
                raise ConfigError(f"{key}.bounds.{name} is not allowed: a bound is set for a fittable quantity "
                                  f"({', '.join(FITTABLE)})")
            b = node.bounds[name]
            if len(b) != 2 or not float(b[0]) < float(b[1]) or not all(math.isfinite(float(v)) for v in b):
                raise ConfigError(f"{key}.bounds.{name}={list(b)} is not allowed: must be [low, high], finite, with "
                                  "low < high")
            if name == "latency_steps" and float(b[1]) > 60:
                raise ConfigError(f"{key}.bounds.latency_steps={list(b)} is not allowed: at most 60 frames (each "
                                  "latency is searched in turn)")


def check_fit(cfg: DictConfig) -> None:
    """`fit` names known quantities, once each, with bounds that hold the nominal value."""
    names = list(cfg.fit)
    if not names:
        raise ConfigError("fit=[] is not allowed: name at least one of " + ", ".join(FITTABLE))
    for name in names:
        if name not in FITTABLE:
            raise ConfigError(f"fit={name} is not allowed: the quantities a calibration fits are {', '.join(FITTABLE)}")
        if names.count(name) > 1:
            raise ConfigError(f"fit={name} is not allowed twice")
        if name not in cfg.calibration.bounds:
            raise ConfigError(f"fit={name} is not allowed without bounds: set calibration.bounds.{name}=[low, high]")
        lo, hi = (float(v) for v in cfg.calibration.bounds[name])
        nominal = 1.0 if name == "flow_scale" else float(cfg.simulator[name])
        if not lo <= nominal <= hi:
            raise ConfigError(f"calibration.bounds.{name}=[{lo:g}, {hi:g}] is not allowed: it excludes the nominal "
                              f"value {nominal:g} (simulator.{name}, where the search starts)" if name != "flow_scale" else
                              f"calibration.bounds.flow_scale=[{lo:g}, {hi:g}] is not allowed: it excludes the nominal 1")
        if name in LOG_SCALE and not lo > 0:
            raise ConfigError(f"calibration.bounds.{name}=[{lo:g}, {hi:g}] is not allowed: it is searched on a log "
                              "scale, so low must be > 0")
        if name == "latency_steps" and (lo != int(lo) or hi != int(hi) or lo < 0):
            raise ConfigError(f"calibration.bounds.latency_steps=[{lo:g}, {hi:g}] is not allowed: must be integers >= 0")
