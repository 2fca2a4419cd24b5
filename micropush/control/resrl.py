"""ResRL-MPC (the paper's method): the nominal MPC plus a contact-gated, bounded learned residual.

u = u_mpc + I_ct alpha v_max pi(o), then the shared envelope (in the simulator). The policy is a
`micropush.learn.networks.ResidualPolicy` file; its forward pass is the only torch used here.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from micropush.control.base import Controller
from micropush.control.mpc import MPCController
from micropush.control.residual import compose, observation
from micropush.task.pushing import TaskObservation

SHIPPED = Path(__file__).resolve().parent.parent / "policies"


def resolve_policy(policy: str) -> Path:
    """A policy path, or the name of a policy shipped in micropush/policies/<name>/policy.pt."""
    path = Path(policy)
    if not path.suffix:
        path = SHIPPED / policy / "policy.pt"
    if not path.exists():
        shipped = sorted(p.parent.name for p in SHIPPED.glob("*/policy.pt"))
        raise FileNotFoundError(
            f"controller.policy={policy!r} is not allowed: no such policy file {path} "
            f"(shipped: {', '.join(shipped) or 'none yet'}; or pass a policy.pt written by mode=train)"
        )
    return path


def trained_alpha(path: Path) -> float | None:
    """The alpha a policy was trained with, from the sidecar mode=train writes beside it (None without one)."""
    sidecar = path.with_suffix(".json")
    if not sidecar.exists():
        return None
    alpha = json.loads(sidecar.read_text()).get("config", {}).get("controller", {}).get("alpha")
    return None if alpha is None else float(alpha)


def load_policy(path: Path):
    import torch

    from micropush.learn.networks import ResidualPolicy

    torch.set_num_threads(1)
    blob = torch.load(path, weights_only=False)
    policy = ResidualPolicy(blob["obs_dim"], 2, blob["hidden"])
    policy.load_state_dict(blob["state_dict"])
    policy.eval()
    return policy


class ResidualMPCController(Controller):
    """Args:
        mpc: the nominal MPC (built from its own config).
        alpha: residual bound fraction; 0 gives the MPC exactly (no policy is loaded).
        policy: path to a policy.pt, or the name of a shipped policy.
        v_max: the shared envelope (px/s).
    """

    name = "resrl"

    def __init__(self, mpc: MPCController, alpha: float = 0.15, policy: str = "resrl_clover_a015", v_max: float = 50.0):
        super().__init__()
        self.mpc, self.alpha, self.v_max = mpc, float(alpha), float(v_max)
        self.policy_path = resolve_policy(policy) if self.alpha > 0 else None
        trained = trained_alpha(self.policy_path) if self.policy_path else None
        if trained is not None and not np.isclose(trained, self.alpha):
            # the policy's actions are fractions of its training bound: another alpha rescales them silently
            raise ValueError(f"controller.alpha={self.alpha} is not allowed with controller.policy={policy!r}: it was "
                             f"trained with alpha={trained} (pass controller.alpha={trained}, or a policy trained with {self.alpha})")
        self.policy = load_policy(self.policy_path) if self.policy_path else None
        self.residual = np.zeros(2)

    def reset(self, rng: np.random.Generator) -> None:
        self.mpc.reset(rng)
        self.residual = np.zeros(2)
        self.phase = ""

    def episode_stats(self) -> dict:
        return self.mpc.episode_stats()

    def act(self, obs: TaskObservation) -> np.ndarray:
        u_mpc = self.mpc.act(obs)
        contact = self.mpc.contact
        action = np.zeros(2)
        if self.policy is not None and contact:
            import torch

            action = self.policy(torch.from_numpy(observation(obs, u_mpc, contact, self.v_max))).numpy().astype(float)
        u, self.residual = compose(u_mpc, action, self.alpha, self.v_max, contact)
        self.nominal = u_mpc
        self.phase = self.mpc.phase
        return u
