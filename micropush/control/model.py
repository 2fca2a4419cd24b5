"""What a controller believes about the plant: its nominal model.

The true plant is the simulator and flow (`simulator.*`, `flow.*`); a controller is built with a
`NominalModel` instead of copies of their values, so that a study can change the plant while the
controllers keep their belief, or change the belief on purpose (`controller.model.*`).
`micropush.build.nominal_model` makes it from the run's simulator and flow config, with the
non-null `controller.model.*` values overriding.
"""

from __future__ import annotations

from dataclasses import dataclass, fields

import numpy as np

from micropush.sim.channel import Channel
from micropush.sim.simulator import mobility_weights


@dataclass(frozen=True)
class NominalModel:
    """The nominal geometry, actuation and flow model (px, s, px/s).

    Attributes:
        robot_radius, cell_radius: a_r, a_c (px).
        v_max: the speed the controller plans with (px/s); envelope_eps: its envelope's
            regulariser (px/s), with which the residual's applied part is computed.
        half_extent: the workspace is [-half_extent, half_extent]^2 (px): the residual's
            observation scale.
        dt: the control step (s).
        tau_act: the actuation lag (s): the robot's rolling velocity follows the command as a
            first-order lag (the delay predictor's model).
        latency_steps: the actuator's latency d (control steps) the controller believes: a
            delay-aware MPC holds the last d commands as fixed inputs.
        mobility_ratio: mu_r / mu_c of the push model (`weights` gives w_r, w_c).
        flow_coupling_robot, flow_coupling_cell: c_r, c_c of the drift model.
        channel: the channel geometry of the flow model.
    """

    robot_radius: float
    cell_radius: float
    v_max: float
    envelope_eps: float
    half_extent: float
    dt: float
    tau_act: float
    latency_steps: float
    mobility_ratio: float
    flow_coupling_robot: float
    flow_coupling_cell: float
    channel: Channel

    @property
    def contact_distance(self) -> float:
        """a_r + a_c (px): centre distance at touch."""
        return float(self.robot_radius + self.cell_radius)

    @property
    def weights(self) -> tuple[float, float]:
        """(w_r, w_c) of the push model."""
        return mobility_weights(self.mobility_ratio)

    def drifts(self, flow_speed: float, p_r: np.ndarray, p_c: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Predicted flow drift of robot and cell (px/s) for a centreline speed (px/s)."""
        ch = self.channel
        d = np.array((ch.dx, ch.dy))
        return (self.flow_coupling_robot * flow_speed * ch.profile(p_r[0], p_r[1]) * d,
                self.flow_coupling_cell * flow_speed * ch.profile(p_c[0], p_c[1]) * d)

    def robot_drift(self, flow_speed: float, x: float, y: float) -> tuple[float, float]:
        """Predicted flow drift of the robot at (x, y) px (px/s) for a centreline speed (px/s), as
        plain floats: what the delay predictor rolls the robot with."""
        ch = self.channel
        s = self.flow_coupling_robot * flow_speed * ch.profile(x, y)
        return s * ch.dx, s * ch.dy

    @classmethod
    def from_plant(cls, simulator: dict, flow: dict, **overrides) -> "NominalModel":
        """The belief that the plant is as configured (`simulator`, `flow`: config mappings), with
        `overrides` (None values ignored) for a deliberate mismatch; channel keys are half_width,
        centreline_y, axis_deg."""
        overrides = {k: v for k, v in overrides.items() if v is not None}
        channel_keys = ("half_width", "centreline_y", "axis_deg")
        channel = Channel(**{k: overrides.pop(k, flow[k]) for k in channel_keys})
        names = [f.name for f in fields(cls) if f.name != "channel"]
        unknown = set(overrides) - set(names)
        if unknown:
            raise ValueError(f"controller.model.{sorted(unknown)[0]} is not allowed: no such nominal-model key "
                             f"(allowed: {', '.join(names + list(channel_keys))})")
        values = {k: float(overrides.get(k, simulator[k])) for k in names}
        return cls(**values, channel=channel)
