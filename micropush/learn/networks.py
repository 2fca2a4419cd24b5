"""SAC networks (TorchRL modules) and the exported deterministic residual policy."""

from __future__ import annotations

from collections.abc import Sequence

import torch
from tensordict.nn import NormalParamExtractor, TensorDictModule
from torch import nn
from torchrl.data import Bounded
from torchrl.modules import MLP, ProbabilisticActor, TanhNormal, ValueOperator


def make_actor(obs_dim: int, act_dim: int, hidden: Sequence[int]) -> ProbabilisticActor:
    """Tanh-Gaussian actor: MLP -> (loc, scale) -> TanhNormal on [-1, 1]^act_dim."""
    net = nn.Sequential(MLP(in_features=obs_dim, out_features=2 * act_dim, num_cells=list(hidden),
                            activation_class=nn.ReLU), NormalParamExtractor())
    module = TensorDictModule(net, in_keys=["observation"], out_keys=["loc", "scale"])
    spec = Bounded(low=-1.0, high=1.0, shape=(act_dim,), dtype=torch.float32)
    return ProbabilisticActor(module, in_keys=["loc", "scale"], spec=spec, distribution_class=TanhNormal,
                              distribution_kwargs={"low": -1.0, "high": 1.0}, return_log_prob=False)


def make_qvalue(obs_dim: int, act_dim: int, hidden: Sequence[int]) -> ValueOperator:
    net = MLP(in_features=obs_dim + act_dim, out_features=1, num_cells=list(hidden), activation_class=nn.ReLU)
    return ValueOperator(net, in_keys=["observation", "action"])


class ResidualPolicy(nn.Module):
    """The deployed policy: frozen observation normaliser, actor MLP, a = tanh(loc) in [-1, 1]^2."""

    def __init__(self, obs_dim: int, act_dim: int, hidden: Sequence[int], clip: float = 10.0, eps: float = 1e-8):
        super().__init__()
        self.hidden = list(hidden)
        self.register_buffer("obs_mean", torch.zeros(obs_dim, dtype=torch.float64))
        self.register_buffer("obs_var", torch.ones(obs_dim, dtype=torch.float64))
        self.clip, self.eps = clip, eps
        self.mlp = MLP(in_features=obs_dim, out_features=2 * act_dim, num_cells=list(hidden), activation_class=nn.ReLU)
        self.act_dim = act_dim

    def normalize(self, obs: torch.Tensor) -> torch.Tensor:
        z = (obs.double() - self.obs_mean) / torch.sqrt(self.obs_var + self.eps)
        return z.clamp(-self.clip, self.clip).float()

    @torch.no_grad()
    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        return torch.tanh(self.mlp(self.normalize(obs))[..., : self.act_dim])

    def save(self, path) -> None:
        """The policy.pt format that `micropush.control.resrl.load_policy` reads."""
        torch.save({"state_dict": self.state_dict(), "hidden": self.hidden, "obs_dim": len(self.obs_mean)}, path)

    @classmethod
    def from_mlp_state(cls, mlp_state: dict, obs_mean, obs_var, hidden: Sequence[int]) -> "ResidualPolicy":
        """From the actor MLP's state dict (loc and scale heads) and the normaliser's statistics."""
        last = max(mlp_state, key=lambda k: int(k.split(".")[0]) if k.endswith("weight") else -1)
        policy = cls(len(obs_mean), mlp_state[last].shape[0] // 2, hidden)
        policy.mlp.load_state_dict(mlp_state)
        policy.obs_mean.copy_(torch.as_tensor(obs_mean, dtype=torch.float64))
        policy.obs_var.copy_(torch.as_tensor(obs_var, dtype=torch.float64))
        return policy

    @classmethod
    def from_actor(cls, actor: ProbabilisticActor, obs_mean, obs_var, hidden: Sequence[int]) -> "ResidualPolicy":
        mlp = actor.module[0].module[0]  # TensorDictModule(Sequential(MLP, NormalParamExtractor))
        return cls.from_mlp_state(mlp.state_dict(), obs_mean, obs_var, hidden)
