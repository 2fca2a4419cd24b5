"""The SAC losses of TorchRL's `SACLoss`, computed on plain tensors from the same parameters.

TorchRL's `SACLoss` is the reference: it owns the parameters (the actor's, the twin critics'
stacked along a leading dimension of 2, their targets, log alpha), `SoftUpdate` moves the targets,
and the optimisers hold its tensors. What it costs on a CPU is not the arithmetic but the
machinery around it (TensorDict copies, vmap, parameter swapping): its forward pass took 11 ms of
a 16 ms update here. `FusedSACLoss` evaluates the same three losses (SAC v2, TD(0) target,
clipped double Q, automatic entropy tuning) with batched matrix products on the stacked critic
weights and returns the same keys, so the training loop can use either (`train.loss`);
tests/test_fused_loss.py checks that both give the same losses and gradients for the same
parameters, batch and random draws.

`precision="bf16"` (opt-in, `train.precision`) runs the hidden-to-hidden products, where nearly
all the arithmetic is, in bfloat16 (about twice as fast on CPUs with AVX512-BF16); the input and
output layers, the Q values, the log-probabilities and the losses stay float32, as do the
parameters and the optimisers. Gradients then differ from float32 by a few per cent (a test
bounds them); the shipped policies were trained in float32.

Shapes: B the batch, 2 the critics; observations [B, obs_dim], actions [B, act_dim] in [-1, 1].
"""

from __future__ import annotations

import math
from pathlib import Path

import torch
from torch import Tensor
from torchrl.objectives import SACLoss

_LOG2 = math.log(2.0)
BF16_FLAGS = ("avx512_bf16", "amx_bf16")


def native_bf16(cpuinfo: str = "/proc/cpuinfo") -> str | None:
    """The CPU flag that gives native bfloat16 arithmetic (AVX512-BF16 or AMX), or None. Without
    one, torch emulates bfloat16 and the opt-in precision is about 10x slower than float32."""
    try:
        flags = set(Path(cpuinfo).read_text().split())
    except OSError:
        return None
    return next((f for f in BF16_FLAGS if f in flags), None)


def tanh_normal_log_prob(u: Tensor, loc: Tensor, scale: Tensor) -> Tensor:
    """log-density of a = tanh(u) for u ~ N(loc, scale), summed over the last axis:
    log N(u) - log|d tanh(u)/du|, the Jacobian in its overflow-free form (as torch's TanhTransform)."""
    return (-((u - loc) ** 2) / (2 * scale**2) - scale.log() - 0.5 * math.log(2 * math.pi)
            - 2.0 * (_LOG2 - u - torch.nn.functional.softplus(-2.0 * u))).sum(-1)


class FusedSACLoss:
    """Same losses as `loss` (a TorchRL `SACLoss` over a Tanh-Normal actor and MLP critics).

    Reads the parameters from `loss` at every call, so that `SoftUpdate`, the optimisers and the
    checkpoints keep working on the `SACLoss` alone.
    """

    def __init__(self, loss: SACLoss, gamma: float, precision: str = "fp32"):
        if loss.loss_function != "l2" or loss._version != 2:
            raise ValueError(f"FusedSACLoss supports SAC v2 with an l2 critic loss, got {loss.loss_function!r} v{loss._version}")
        if precision not in ("fp32", "bf16"):
            raise ValueError(f"train.precision={precision!r} is not allowed: must be one of fp32, bf16")
        self.loss, self.gamma = loss, gamma
        self.low = torch.bfloat16 if precision == "bf16" else None  # dtype of the hidden-to-hidden products
        actor_seq = loss.actor_network.module[0].module  # Sequential(MLP, NormalParamExtractor)
        self.extract = actor_seq[1]
        self.actor_linears = [m for m in actor_seq[0].modules() if isinstance(m, torch.nn.Linear)]
        q = loss.qvalue_network_params.flatten_keys()
        self.q_keys = sorted({k.rsplit(".", 1)[0] for k in q.keys()}, key=lambda k: int(k.rsplit(".", 1)[1]))
        # the critics' layers in order: a Linear's stacked weight is [2, out, in], a LayerNorm's [2, h]
        self.q_norm = [q[f"{k}.weight"].dim() == 2 for k in self.q_keys]
        self.q_eps = next((m.eps for m in loss.qvalue_network.modules() if isinstance(m, torch.nn.LayerNorm)), None)
        self.target_entropy = float(loss.target_entropy)

    # ------------------------------------------------------------------ pieces
    def _layers(self, pairs: list[tuple[Tensor, Tensor]]) -> list[tuple[Tensor, Tensor]]:
        """(weight, bias) per layer, the hidden-to-hidden ones cast to the low precision (once per
        call of the loss, however many passes use them)."""
        last = len(pairs) - 1
        return [(w.to(self.low), b.to(self.low)) if self.low is not None and 0 < i < last else (w, b)
                for i, (w, b) in enumerate(pairs)]

    @staticmethod
    def _mlp(layers: list[tuple[Tensor, Tensor]], x: Tensor, affine) -> Tensor:
        """ReLU MLP; `affine(x, w, b)` is one layer's product (linear for the actor, batched for the critics)."""
        last = len(layers) - 1
        for i, (w, b) in enumerate(layers):
            x = affine(x.to(w.dtype), w, b)
            if i < last:
                x = torch.relu(x)
        return x

    def _policy(self, actor: list[tuple[Tensor, Tensor]], obs: Tensor) -> tuple[Tensor, Tensor]:
        """A reparameterised Tanh-Normal draw and its log-probability (summed over the action)."""
        loc, scale = self.extract(self._mlp(actor, obs, torch.nn.functional.linear))
        u = torch.distributions.Normal(loc, scale, validate_args=False).rsample()  # SACLoss's draw
        return torch.tanh(u), tanh_normal_log_prob(u, loc, scale)

    def _critic_layers(self, params) -> list[tuple[Tensor, Tensor]]:
        """(weight, bias) of the critics' layers, LayerNorms included; the hidden-to-hidden products
        in the low precision, the LayerNorms in float32."""
        pairs = [(params[f"{k}.weight"], params[f"{k}.bias"]) for k in self.q_keys]
        if not any(self.q_norm):
            return self._layers(pairs)
        linear = [i for i, norm in enumerate(self.q_norm) if not norm]
        cast = dict(zip(linear, self._layers([pairs[i] for i in linear])))
        return [cast.get(i, pair) for i, pair in enumerate(pairs)]

    def _critics(self, layers: list[tuple[Tensor, Tensor]], obs: Tensor, action: Tensor) -> Tensor:
        """Both critics' Q(s, a): [2, B]."""
        x = torch.cat([obs, action], dim=-1).expand(2, -1, -1)
        if not any(self.q_norm):
            return self._mlp(layers, x, lambda x, w, b: torch.baddbmm(b.unsqueeze(1), x, w.transpose(1, 2))).squeeze(-1)
        # TorchRL's MLP with a norm: Linear, LayerNorm, ReLU per hidden layer, then the output Linear
        for i, ((w, b), norm) in enumerate(zip(layers, self.q_norm)):
            if norm:
                x = torch.relu(torch.nn.functional.layer_norm(x.float(), x.shape[-1:], eps=self.q_eps) * w.unsqueeze(1) + b.unsqueeze(1))
            else:
                x = torch.baddbmm(b.unsqueeze(1), x.to(w.dtype), w.transpose(1, 2))
        return x.float().squeeze(-1)

    # ------------------------------------------------------------------ the losses
    def __call__(self, obs: Tensor, action: Tensor, reward: Tensor, next_obs: Tensor, terminated: Tensor) -> dict[str, Tensor]:
        """Losses for one batch; `reward` and `terminated` are [B] or [B, 1]."""
        loss = self.loss
        alpha = loss.log_alpha.detach().exp()
        q_params = loss.qvalue_network_params.flatten_keys()
        reward, terminated = reward.reshape(-1), terminated.reshape(-1)
        actor = self._layers([(m.weight, m.bias) for m in self.actor_linears])
        critics = self._critic_layers(q_params)
        # the draws in SACLoss's order: the next action (target) first, then the actor's
        with torch.no_grad():
            next_action, next_log_prob = self._policy(actor, next_obs)
            q_next = self._critics(self._critic_layers(loss.target_qvalue_network_params.flatten_keys()), next_obs, next_action)
            next_value = (q_next - alpha * next_log_prob).min(0).values
            target = reward + self.gamma * (~terminated).to(reward.dtype) * next_value
        pred = self._critics(critics, obs, action)
        loss_qvalue = ((pred - target) ** 2).sum(0).mean()
        new_action, log_prob = self._policy(actor, obs)
        # the actor's loss moves the action through the critics, not the critics themselves
        min_q = self._critics([(w.detach(), b.detach()) for w, b in critics], obs, new_action).min(0).values
        loss_actor = (alpha * log_prob - min_q).mean()
        loss_alpha = (-loss.log_alpha * (log_prob.detach() + self.target_entropy)).mean()
        return {"loss_actor": loss_actor, "loss_qvalue": loss_qvalue, "loss_alpha": loss_alpha,
                "alpha": alpha, "entropy": -log_prob.detach().mean()}
