"""SAC networks (TorchRL modules), and the deployed policy made from the trained actor."""

from __future__ import annotations

from collections.abc import Sequence

import torch
from tensordict.nn import NormalParamExtractor, TensorDictModule
from torch import nn
from torchrl.data import Bounded
from torchrl.modules import MLP, ProbabilisticActor, TanhNormal, ValueOperator

from micropush.control.policy_file import ResidualPolicy


def make_actor(obs_dim: int, act_dim: int, hidden: Sequence[int]) -> ProbabilisticActor:
    """Tanh-Gaussian actor: MLP -> (loc, scale) -> TanhNormal on [-1, 1]^act_dim."""
    net = nn.Sequential(MLP(in_features=obs_dim, out_features=2 * act_dim, num_cells=list(hidden),
                            activation_class=nn.ReLU), NormalParamExtractor())
    module = TensorDictModule(net, in_keys=["observation"], out_keys=["loc", "scale"])
    spec = Bounded(low=-1.0, high=1.0, shape=(act_dim,), dtype=torch.float32)
    return ProbabilisticActor(module, in_keys=["loc", "scale"], spec=spec, distribution_class=TanhNormal,
                              distribution_kwargs={"low": -1.0, "high": 1.0}, return_log_prob=False)


def make_qvalue(obs_dim: int, act_dim: int, hidden: Sequence[int], layernorm: bool = False) -> ValueOperator:
    """Q(s, a): ReLU MLP; `layernorm` puts a LayerNorm between each hidden layer's product and its
    ReLU (DAWN's critic normalisation, arXiv 2602.10539)."""
    norm = {"norm_class": nn.LayerNorm, "norm_kwargs": [{"normalized_shape": h} for h in hidden]} if layernorm else {}
    net = MLP(in_features=obs_dim + act_dim, out_features=1, num_cells=list(hidden), activation_class=nn.ReLU, **norm)
    return ValueOperator(net, in_keys=["observation", "action"])


def policy_from_actor(actor: ProbabilisticActor, obs_mean, obs_var, hidden: Sequence[int]) -> ResidualPolicy:
    """The deterministic deployed policy of a trained actor, with the frozen normaliser."""
    mlp = actor.module[0].module[0]  # TensorDictModule(Sequential(MLP, NormalParamExtractor))
    return ResidualPolicy.from_mlp_state(mlp.state_dict(), obs_mean, obs_var, hidden)
