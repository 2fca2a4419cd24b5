"""ResRL-MPC (the paper's method): the nominal MPC plus a contact-gated, bounded learned residual.

u = u_mpc + I_ct alpha v_max pi(o), then the shared envelope (in the simulator). The policy is a
`micropush.control.policy_file` file (read with torch); its forward pass runs in numpy.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from micropush.control.base import Controller
from micropush.control.model import NominalModel
from micropush.control.mpc import MPCController
from micropush.control.policy_file import (
    NumpyPolicy,
    ResidualPolicy,
    load_policy,
    policy_settings,
    read_sidecar,
    resolve_policy,
    sidecar_path,
    trained_alpha,
)
from micropush.control.residual import compose, obs_dim, observation
from micropush.task.pushing import TaskObservation


def trained_step(sidecar: dict | None) -> float | None:
    """The control step (s) a policy's training ran at, from its sidecar's config: the camera's
    frame interval where one set it, else the simulator's dt; None where it is not recorded."""
    config = (sidecar or {}).get("config") or {}
    dt = (config.get("simulator") or {}).get("dt")
    rate = (config.get("sensing") or {}).get("frame_rate")
    if dt is None:
        return None
    return 1.0 / float(rate) if rate is not None and float(rate) * float(dt) < 1.0 - 1e-9 else float(dt)


class ResidualMPCController(Controller):
    """Args:
        mpc: the nominal MPC, or a factory `mpc(model=...)` of one (what Hydra builds from
            `controller.mpc`, so that the MPC gets this controller's nominal model).
        alpha: residual bound fraction; 0 gives the MPC exactly (no policy is loaded).
        policy: path to a policy.pt, or the name of a shipped policy; or a `ResidualPolicy`; None:
            no policy (the actions come from outside, through `apply`: the training environment).
        model: the nominal model a factory `mpc` is built with.
        gate: the contact gate (False: the ablation whose residual acts in every phase).
        observe_flow: the policy also sees the measured centreline speed (a 17-d observation).
        unrecorded_policy: accept a policy file without its sidecar (whose alpha, gate and
            inputs are then the ones given here).
        nominal: the name of the nominal MPC (conf/controller/nominal/<name>); a policy trained
            on another one is refused, since its residual corrects that MPC's commands.
    """

    def __init__(self, mpc: MPCController | Callable[..., MPCController], *, alpha: float,
                 policy: str | ResidualPolicy | None, gate: bool, observe_flow: bool, unrecorded_policy: bool,
                 nominal: str, model: NominalModel | None = None):
        super().__init__()
        if not isinstance(mpc, MPCController) and model is None:
            raise TypeError("a factory mpc needs the nominal model it is built with (model=...)")
        self.mpc = mpc if isinstance(mpc, MPCController) else mpc(model=model)
        self.model = self.mpc.model
        self.alpha, self.v_max = float(alpha), float(self.model.v_max)
        self.gate, self.observe_flow = bool(gate), bool(observe_flow)
        self.nominal_name = str(nominal)  # (self.nominal is the MPC's command of the step)
        self.policy: ResidualPolicy | None = None
        # the control step it acts at (s; its observation's velocities are px/s, its action held
        # for the step) and the one its policy was trained at (None: not recorded, or no file)
        self.dt, self.trained_dt = float(self.model.dt), None
        if isinstance(policy, ResidualPolicy):
            self.policy = policy
        elif self.alpha > 0 and policy is not None:
            import torch

            # one torch thread: a multi-threaded pool in this process would deadlock the worker
            # processes that eval.workers forks from it
            torch.set_num_threads(1)
            path = resolve_policy(policy)
            self.policy = load_policy(path)  # first: a file that is no policy says so
            if read_sidecar(path) is None and not unrecorded_policy:
                # without policy.json nothing says which alpha, gate and inputs the policy was trained for
                raise ValueError(f"controller.policy={policy!r} is not allowed: it has no sidecar {sidecar_path(path).name} "
                                 "recording its training's alpha, gate and inputs; pass controller.unrecorded_policy=true to "
                                 "run it with controller.alpha, controller.gate and controller.observe_flow as given")
            trained = trained_alpha(path)
            if trained is not None and not np.isclose(trained, self.alpha):
                # the policy's actions are fractions of its training bound: another alpha rescales them silently
                raise ValueError(f"controller.alpha={self.alpha} is not allowed with controller.policy={policy!r}: it was "
                                 f"trained with alpha={trained} (pass controller.alpha={trained}, or a policy trained with {self.alpha})")
            self.trained_dt = trained_step(read_sidecar(path))
            settings = policy_settings(path)
            trained_on = settings.get("nominal", "mpc")
            if trained_on != self.nominal_name:
                raise ValueError(f"controller/nominal={self.nominal_name} is not allowed with controller.policy={policy!r}: it was "
                                 f"trained on controller/nominal={trained_on} (pass controller/nominal={trained_on})")
            for key, value in (("gate", self.gate), ("observe_flow", self.observe_flow)):
                if key in settings and settings[key] != value:
                    raise ValueError(f"controller.{key}={value} is not allowed with controller.policy={policy!r}: it was "
                                     f"trained with controller.{key}={settings[key]}")
        if self.policy is not None and len(self.policy.obs_mean) != obs_dim(self.observe_flow):
            raise ValueError(f"controller.observe_flow={self.observe_flow} needs a policy of {obs_dim(self.observe_flow)} "
                             f"inputs; controller.policy has {len(self.policy.obs_mean)}")
        # the control path runs the frozen MLP in numpy: a torch call per step costs more than the net
        self.forward = NumpyPolicy(self.policy) if self.policy is not None else None
        self.residual = np.zeros(2)

    @classmethod
    def around(cls, mpc: MPCController, *, alpha: float, policy: ResidualPolicy | None, gate: bool,
               observe_flow: bool) -> "ResidualMPCController":
        """The residual over a built MPC with a policy in memory, or None (the actions then come
        through `apply`): how training and its validation run it. No file, so no sidecar to check."""
        return cls(mpc, alpha=alpha, policy=policy, gate=gate, observe_flow=observe_flow, unrecorded_policy=True,
                   nominal="")

    def reset(self, rng: np.random.Generator) -> None:
        self.mpc.reset(rng)
        self.residual = np.zeros(2)
        self.action = np.zeros(2)
        self.phase = ""

    def episode_stats(self) -> dict:
        return self.mpc.episode_stats()

    def set_time_limit(self, seconds: float) -> None:
        """Bound the nominal MPC's solves (s; `MPCController.set_time_limit`)."""
        self.mpc.set_time_limit(seconds)

    def act(self, obs: TaskObservation) -> np.ndarray:
        u_mpc, contact = self.nominal_command(obs)
        action = np.zeros(2)
        if self.forward is not None and (contact or not self.gate):
            action = self.forward(self.policy_input(obs, u_mpc, contact))
        return self.apply(u_mpc, action, contact)

    # act in three parts, which the training environment calls with the learner's action between
    def nominal_command(self, obs: TaskObservation) -> tuple[np.ndarray, bool]:
        """The MPC's command u_mpc (px/s) for `obs` and its contact estimate I_ct."""
        return self.mpc.act(obs), self.mpc.contact

    def policy_input(self, obs: TaskObservation, u_mpc: np.ndarray, contact: bool) -> np.ndarray:
        """The policy's observation (model.md section 8; 17 inputs when it sees the flow)."""
        return observation(obs, u_mpc, contact, self.v_max, 2.0 * self.model.half_extent, self.observe_flow)

    def apply(self, u_mpc: np.ndarray, action: np.ndarray, contact: bool) -> np.ndarray:
        """The command u = u_mpc + I_ct alpha v_max a for the action a in [-1, 1]^2 (before the
        envelope); records the applied residual, the nominal command, the action and the phase."""
        u, self.residual = compose(u_mpc, action, self.alpha, self.v_max, contact, eps=self.model.envelope_eps,
                                   gate=self.gate)
        self.nominal = u_mpc
        self.action = np.clip(action, -1.0, 1.0) if (contact or not self.gate) else np.zeros(2)
        self.phase = self.mpc.phase
        return u
