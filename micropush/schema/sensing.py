"""The sensing schemas: what a controller sees (px, s, Hz)."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Optional

from omegaconf import DictConfig

from micropush.schema.fields import ConfigError, _v


@dataclass
class StateSensingSchema:
    # the simulator's own sensing (simulator.position_noise, simulator.velocity_filter_tau)
    _target_: Optional[str] = None
    predict: bool = False                # delay compensation over simulator.latency_steps
    predict_drift: str = _v(choices=("none", "measured"))
    observe_drift: bool = False          # the drift observer's flow_estimate in the observation
    observer_tau: float = _v(gt=0, le=100, unit="s")


# upper bounds: a camera's real range, far beyond: a 12-bit sensor reads at most 4095 DN, a full
# well holds up to 1e6 electrons, a tracked object accelerates at most a few 1e4 px/s^2; beyond
# them the renderer's and the filter's arithmetic overflows (1e160 and up)
@dataclass
class MicroscopeSchema:
    _target_: str = "micropush.sensing.render.Microscope"
    width: int = _v(ge=32, le=8192, unit="px")
    height: int = _v(ge=32, le=8192, unit="px")
    px_size: float = _v(gt=0, le=100, unit="um per image px")
    bit_depth: int = _v(choices=(8, 12))
    background: float = _v(gt=0, le=1)
    vignetting: float = _v(ge=0, lt=1)
    drift: float = _v(ge=0, lt=1)
    drift_period: float = _v(gt=0, le=1e6, unit="s")
    psf_sigma: float = _v(gt=0, le=20, unit="px")
    exposure: float = _v(ge=0, le=1, unit="s")
    robot_contrast: float = _v(gt=0, le=1)
    cell_contrast: float = _v(ge=0, le=1)
    ring_contrast: float = _v(ge=0, le=1)
    ring_width: float = _v(gt=0, le=20, unit="px")
    full_well: float = _v(gt=0, le=1e7, unit="electrons")
    read_noise: float = _v(ge=0, le=1e4, unit="DN")
    blur_samples: int = _v(ge=1, le=32)

    @staticmethod
    def cross_check(node: DictConfig, key: str) -> None:
        if not node.cell_contrast + node.ring_contrast < 1:
            raise ConfigError(f"{key}.ring_contrast={node.ring_contrast!r} is not allowed with {key}.cell_contrast="
                              f"{node.cell_contrast!r}: together they must stay below 1 (a cell darker than black)")


@dataclass
class CameraSensingSchema:
    _target_: str = "micropush.sensing.camera.CameraSensing"
    microscope: MicroscopeSchema = field(default_factory=MicroscopeSchema)
    frame_rate: float = _v(gt=0, le=1000, unit="Hz; at most the control rate 1/simulator.dt")
    latency: int = _v(ge=0, le=100, unit="frames")
    drop: float = _v(ge=0, lt=1)
    locator: str = _v(choices=("opencv", "trackpy"))
    crop: int = _v(ge=8, le=1024, unit="px")
    robot_depth: float = _v(gt=0, lt=1)
    cell_depth: float = _v(gt=0, lt=1)
    search_after: int = _v(ge=1, le=10000, unit="frames")
    accel_sigma: float = _v(gt=0, le=1e7, unit="px/s^2")
    meas_sigma: float = _v(gt=0, le=1e4, unit="px")
    save_frames: bool = False
    predict: bool = True                 # delay compensation over latency + simulator.latency_steps
    predict_drift: str = _v(choices=("none", "measured"))
    observe_drift: bool = False
    observer_tau: float = _v(gt=0, le=100, unit="s")
