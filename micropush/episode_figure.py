"""The scene of an episode, drawn once: the channel flow, the reference curve, the active waypoint
and its reach circle, robot and cell with their trails, contact, the command and the residual.

The viewer (`micropush.view`), `make video` and the snapshot figure all draw with `Scene`. Its
sizes come from the run's config (`Geometry.from_config`: a run's `.hydra/config.yaml` or a tidy
result row with dotted column names), never from constants written here.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from micropush.sim.channel import Channel

TRAIL_S = 3.0  # s of trail behind each body
ARROW_S = 0.5  # s: the command and residual arrows show where they would move the robot in this time


class SceneError(ValueError):
    """A run's config lacks a size the scene needs: the message is one line."""


def _lookup(cfg, key: str, required: bool = True):
    """`key` (dotted) of a nested config (DictConfig or dict) or of a flat row with dotted names
    (a pandas Series of a tidy result file)."""
    try:
        value = cfg[key]
    except (KeyError, TypeError, IndexError):
        value = cfg
        for part in key.split("."):
            try:
                value = value[part]
            except (KeyError, TypeError, IndexError):
                value = None
                break
    if value is None or (isinstance(value, float) and value != value):
        if required:
            raise SceneError(f"{key} is missing from the run's config: the scene is drawn to the run's own sizes")
        return None
    return value


@dataclass(frozen=True)
class Geometry:
    """The sizes a scene is drawn to (px, px/s, s), as the run was configured."""

    robot_radius: float  # px
    cell_radius: float  # px
    reach_radius: float  # px
    max_cte: float  # px: the failure line
    half_extent: float  # px: the workspace is [-half_extent, half_extent]^2
    channel: Channel
    flow_peak: float  # px/s: the largest centreline speed the flow can take (the arrows' scale)
    dt: float  # s per control step

    @classmethod
    def from_config(cls, cfg) -> "Geometry":
        get = lambda key: float(_lookup(cfg, key))  # noqa: E731
        # a still flow has no speed bound: its arrows (all zero) are drawn to a 1 px/s scale
        bounds = [abs(float(v)) for v in (_lookup(cfg, k, required=False) for k in ("flow.u_max", "flow.u_min",
                                                                                     "flow.speed")) if v is not None]
        return cls(robot_radius=get("simulator.robot_radius"), cell_radius=get("simulator.cell_radius"),
                   reach_radius=get("task.reach_radius"), max_cte=get("task.max_cte"),
                   half_extent=get("simulator.half_extent"),
                   channel=Channel(get("flow.half_width"), get("flow.centreline_y"), get("flow.axis_deg")),
                   flow_peak=max([1.0, *bounds]) * get("flow.scale"), dt=get("simulator.dt"))


def reference(cols: Mapping[str, np.ndarray], cfg=None) -> np.ndarray:
    """The closed reference curve (n + 1, 2) px: the configured curve where the run's config builds
    it and the task does not move it per episode, else the waypoints the episode was given."""
    if cfg is not None and not _lookup(cfg, "task.randomize", required=False):
        try:
            from hydra.utils import instantiate

            w = np.asarray(instantiate(cfg["curve"]), dtype=float)
            return np.vstack([w, w[:1]])
        except Exception:  # noqa: BLE001 - a curve that cannot be built here (its file moved): the visited waypoints
            pass
    _, first = np.unique(np.asarray(cols["waypoint"]), return_index=True)
    pts = np.stack([np.asarray(cols["goal_x"])[first], np.asarray(cols["goal_y"])[first]], axis=1)
    return np.vstack([pts, pts[:1]])


def frame_on(ref: np.ndarray, geo: Geometry) -> tuple[np.ndarray, float]:
    """Centre (px) and half-span (px) of a square view on the curve, with room for the bodies and the
    failure band, inside the workspace."""
    margin = 2 * (geo.robot_radius + geo.cell_radius) + geo.max_cte
    lo = np.maximum(ref.min(axis=0) - margin, -geo.half_extent)
    hi = np.minimum(ref.max(axis=0) + margin, geo.half_extent)
    return (lo + hi) / 2, float((hi - lo).max()) / 2


class Scene:
    """An episode's scene on one matplotlib axes; `show(cols, k)` moves it to control step k.

    `cols` holds the trace columns (micropush.rollout.TRACE_COLUMNS) as arrays. `status` adds the
    text box (time, step, waypoint, phase, flow, |CTE|); `legend` places the legend right of the axes.
    """

    def __init__(self, ax, geo: Geometry, ref: np.ndarray, status: bool = True, legend: bool = True,
                 fontsize: float = 7):
        import matplotlib.pyplot as plt

        self.ax, self.geo = ax, geo
        centre, span = frame_on(ref, geo)
        ax.set_xlim(centre[0] - span, centre[0] + span)
        ax.set_ylim(centre[1] - span, centre[1] + span)
        ax.set_aspect("equal")
        ax.tick_params(labelsize=fontsize)
        ax.set_xlabel("x (px)", fontsize=fontsize)
        ax.set_ylabel("y (px)", fontsize=fontsize)
        self.gx, self.gy = np.meshgrid(np.linspace(centre[0] - 0.9 * span, centre[0] + 0.9 * span, 9),
                                       np.linspace(centre[1] - 0.9 * span, centre[1] + 0.9 * span, 9))
        self.profile = np.vectorize(geo.channel.profile)(self.gx, self.gy)
        self.d = np.array((geo.channel.dx, geo.channel.dy))
        self.quiver = ax.quiver(self.gx, self.gy, np.zeros_like(self.gx), np.zeros_like(self.gy), color="0.75",
                                scale=8 * geo.flow_peak, width=0.004, zorder=0)
        # under the bodies: a still and a blitted frame (moving artists over the still parts) agree
        ax.plot(ref[:, 0], ref[:, 1], "--", color="orange", lw=1, label="reference", zorder=0.5)
        self.trail_c, = ax.plot([], [], color="green", lw=0.8, alpha=0.6, label=f"cell trail ({TRAIL_S:g} s)")
        self.trail_r, = ax.plot([], [], color="blue", lw=0.8, alpha=0.6, label=f"robot trail ({TRAIL_S:g} s)")
        self.cell = plt.Circle((0, 0), geo.cell_radius, facecolor="green", alpha=0.5, edgecolor="green", lw=2,
                               label="cell (red rim: contact)")
        self.robot = plt.Circle((0, 0), geo.robot_radius, facecolor="blue", alpha=0.5, label="robot")
        self.reach = plt.Circle((0, 0), geo.reach_radius, fill=False, color="red", lw=1.5, zorder=5,
                                label=f"reach ({geo.reach_radius:g} px)")
        for patch in (self.cell, self.robot, self.reach):
            ax.add_patch(patch)
        self.goal, = ax.plot([], [], "r+", ms=8, label="active waypoint")
        arrow = {"angles": "xy", "scale_units": "xy", "scale": 1, "width": 0.005}
        self.cmd = ax.quiver([0], [0], [0], [0], color="black", label=f"command ({ARROW_S:g} s)", **arrow)
        self.res = ax.quiver([0], [0], [0], [0], color="magenta", label=f"residual ({ARROW_S:g} s)", **arrow)
        # the status on a white box, above the flow arrows
        self.text = ax.text(0.01, 0.99, "", transform=ax.transAxes, va="top", fontsize=fontsize + 1, family="monospace",
                            zorder=10, bbox={"facecolor": "white", "alpha": 0.95, "edgecolor": "none", "pad": 2}) \
            if status else None
        if legend:
            ax.legend(fontsize=fontsize - 1, loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0.0)

    def artists(self) -> list:
        """The artists that change from frame to frame (drawn over a still background when blitting)."""
        moving = [self.trail_c, self.trail_r, self.cell, self.robot, self.reach, self.goal, self.cmd, self.res,
                  self.quiver]
        return moving + ([self.text] if self.text is not None else [])

    def show(self, c: Mapping[str, np.ndarray], k: int) -> None:
        lo = max(0, k - int(TRAIL_S / self.geo.dt))
        self.trail_c.set_data(c["cell_x"][lo:k + 1], c["cell_y"][lo:k + 1])
        self.trail_r.set_data(c["robot_x"][lo:k + 1], c["robot_y"][lo:k + 1])
        self.cell.center = (c["cell_x"][k], c["cell_y"][k])
        self.cell.set_edgecolor("red" if c["contact"][k] else "green")
        self.robot.center = (c["robot_x"][k], c["robot_y"][k])
        self.reach.center = (c["goal_x"][k], c["goal_y"][k])
        self.goal.set_data([c["goal_x"][k]], [c["goal_y"][k]])
        u = np.array((c["u_x"][k], c["u_y"][k]))
        du = u - np.array((c["u_nom_x"][k], c["u_nom_y"][k]))
        for arrow, v in ((self.cmd, u), (self.res, du)):
            arrow.set_offsets([[c["robot_x"][k], c["robot_y"][k]]])
            arrow.set_UVC([ARROW_S * v[0]], [ARROW_S * v[1]])
        speed = c["flow_speed"][k]
        self.quiver.set_UVC(speed * self.profile * self.d[0], speed * self.profile * self.d[1])
        if self.text is not None:
            self.text.set_text(f"t = {c['t'][k]:6.2f} s  step {int(c['step'][k]):4d}  waypoint {int(c['waypoint'][k]):3d}\n"
                               f"phase {c['phase'][k]:8s} flow {speed:+6.2f} px/s  |CTE| {abs(c['cte'][k]):5.2f} px")
