"""The actuation interface every controller's command goes through.

A controller returns a planar velocity command u (px/s). The shared speed envelope clips its
norm to v_max; the interface then expresses it as a rotating magnetic field with heading psi (rad)
and frequency f (Hz) through the calibration k_f (px/s per Hz).
"""

from __future__ import annotations

import math

import numpy as np

V_MAX = 50.0  # px/s, the paper's shared envelope
ENVELOPE_EPS = 1e-6  # px/s, the paper's epsilon


def envelope(u: np.ndarray, v_max: float = V_MAX, eps: float = ENVELOPE_EPS) -> np.ndarray:
    """Clip a planar command to the shared speed envelope: u * min(1, v_max / (|u| + eps)).

    Args:
        u: command (px/s), shape (2,).
        v_max: envelope radius (px/s).
        eps: regulariser of the norm (px/s).

    Returns:
        The clipped command (px/s), a new float array of shape (2,).
    """
    ux, uy = float(u[0]), float(u[1])
    scale = min(1.0, v_max / (math.hypot(ux, uy) + eps))
    return np.array((ux * scale, uy * scale))


def field_command(ux: float, uy: float, k_f: float, last_heading: float) -> tuple[float, float]:
    """Express an (enveloped) velocity command as a rotating field.

    Args:
        ux, uy: command (px/s).
        k_f: calibration, rolling speed per field frequency (px/s per Hz).
        last_heading: heading (rad) kept when the command is zero, since a zero field has none.

    Returns:
        (heading psi in rad, frequency f in Hz).
    """
    speed = math.hypot(ux, uy)
    heading = math.atan2(uy, ux) if speed > 0.0 else last_heading
    return heading, speed / k_f
