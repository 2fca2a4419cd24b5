"""The contact-gated residual of ResRL-MPC: composition and the policy's observation (numpy).

The same two functions run in training (the TorchRL environment) and in evaluation (the
`ResidualMPCController`), so what the policy learned on is what it is judged on.
"""

from __future__ import annotations

import math

import numpy as np

from micropush.sim.actuation import envelope
from micropush.task.pushing import TaskObservation
from micropush.task.waypoints import signed_cte

OBS_DIM = 16          # the paper's observation
OBS_DIM_FLOW = 17     # ... plus the measured centreline speed (controller.observe_flow)


def obs_dim(observe_flow: bool) -> int:
    """The policy's input count: 16, or 17 when it also sees the flow."""
    return OBS_DIM_FLOW if observe_flow else OBS_DIM


def compose(u_mpc: np.ndarray, action: np.ndarray, alpha: float, v_max: float, contact: bool, *,
            eps: float, gate: bool) -> tuple[np.ndarray, np.ndarray]:
    """u = u_mpc + I_ct alpha v_max a (the simulator then applies the shared envelope).

    Args:
        u_mpc: nominal command (px/s).
        action: policy action, clipped to [-1, 1]^2.
        alpha: residual bound fraction; v_max, eps: the envelope (px/s).
        contact: the contact indicator I_ct gating the residual.
        gate: False for the ablation without the contact gate (the residual acts in every phase).

    Returns:
        (command u before the envelope in px/s, applied residual du = envelope(u) - u_mpc in px/s,
        zero when the gate is off).
    """
    if (gate and not contact) or alpha == 0.0:
        return u_mpc, np.zeros(2)
    du = alpha * v_max * np.clip(np.asarray(action, dtype=float), -1.0, 1.0)
    u = u_mpc + du
    return u, envelope(u, v_max, eps) - u_mpc


def observation(obs: TaskObservation, u_mpc: np.ndarray, contact: bool, v_max: float, extent: float,
                observe_flow: bool = False) -> np.ndarray:
    """The 16-d policy observation of model.md section 8, task-scale normalised (float32).

    [p_c - p_r, g - p_c, v_r, v_c, cos th, sin th, u_mpc, I_ct, t, e]: positions and e divided by
    the workspace's width `extent` (px; 400 for the shipped workspace), velocities and u_mpc by v_max, unit vectors clipped to [-1, 1]. e is
    the signed CTE of the sensed cell position. With `observe_flow` a 17th entry, the measured
    centreline speed / v_max (what the flow-aware MPC knows).
    """
    g, t = obs.goal, obs.tangent
    cte = signed_cte(obs.p_c[0], obs.p_c[1], g[0], g[1], t[0], t[1])
    s = 1.0 / extent
    v = 1.0 / v_max
    return np.array((
        (obs.p_c[0] - obs.p_r[0]) * s, (obs.p_c[1] - obs.p_r[1]) * s,
        (g[0] - obs.p_c[0]) * s, (g[1] - obs.p_c[1]) * s,
        obs.v_r[0] * v, obs.v_r[1] * v, obs.v_c[0] * v, obs.v_c[1] * v,
        math.cos(obs.heading), math.sin(obs.heading),
        u_mpc[0] * v, u_mpc[1] * v,
        1.0 if contact else 0.0,
        min(1.0, max(-1.0, t[0])), min(1.0, max(-1.0, t[1])),
        cte * s,
    ) + ((obs.flow_speed * v,) if observe_flow else ()), dtype=np.float32)
