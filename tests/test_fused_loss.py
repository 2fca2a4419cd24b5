"""The fused SAC losses equal TorchRL's SACLoss: same parameters, batch and random draws."""

import numpy as np
import pytest
import torch
from tensordict import TensorDict
from torchrl.data import Bounded
from torchrl.objectives import SACLoss, SoftUpdate

from micropush.learn.fused_loss import FusedSACLoss
from micropush.learn.networks import make_actor, make_qvalue

KEYS = ("loss_actor", "loss_qvalue", "loss_alpha", "alpha", "entropy")


def make_loss(log_alpha: float, layernorm: bool = False) -> SACLoss:
    torch.manual_seed(0)
    loss = SACLoss(make_actor(16, 2, [64, 64]), make_qvalue(16, 2, [64, 64], layernorm), num_qvalue_nets=2,
                   loss_function="l2", action_spec=Bounded(-1.0, 1.0, (2,)), alpha_init=1.0, target_entropy="auto")
    loss.make_value_estimator(gamma=0.99)
    SoftUpdate(loss, tau=0.005)  # as in training (SACLoss warns about targets without an updater)
    with torch.no_grad():
        loss.log_alpha.fill_(log_alpha)
        # targets apart from the online critics, as they are after training starts
        for v in loss.target_qvalue_network_params.flatten_keys().values():
            v.add_(0.05 * torch.randn_like(v))
    return loss


def batch(n: int = 64):
    g = torch.Generator().manual_seed(1)
    obs, next_obs = torch.randn(n, 16, generator=g), torch.randn(n, 16, generator=g)
    action = torch.rand(n, 2, generator=g) * 2 - 1
    reward = torch.randn(n, 1, generator=g)
    terminated = torch.rand(n, 1, generator=g) < 0.2
    return obs, action, reward, next_obs, terminated


def losses_and_grads(loss: SACLoss, out: dict):
    params = [*loss.actor_network_params.flatten_keys().values(),
              *loss.qvalue_network_params.flatten_keys().values(), loss.log_alpha]
    for p in params:
        p.grad = None
    (out["loss_actor"] + out["loss_qvalue"] + out["loss_alpha"]).backward()
    return {k: float(out[k].detach()) for k in KEYS}, [p.grad.clone() for p in params]


@pytest.mark.parametrize("log_alpha,layernorm", [(0.0, False), (-2.0, False), (-2.0, True)])
def test_fused_losses_and_gradients_equal_sacloss(log_alpha, layernorm):
    loss = make_loss(log_alpha, layernorm)
    if layernorm:  # the norms' own parameters are apart from their initial 1 and 0, so they count
        q = loss.qvalue_network_params.flatten_keys()
        norms = [k.removesuffix(".weight") for k, v in q.items() if k.endswith(".weight") and v.dim() == 2]
        assert len(norms) == 2  # one LayerNorm per hidden layer, stacked over the two critics
        with torch.no_grad():
            for k in norms:
                q[f"{k}.weight"].add_(0.2 * torch.randn_like(q[f"{k}.weight"]))
                q[f"{k}.bias"].add_(0.2 * torch.randn_like(q[f"{k}.bias"]))
    obs, action, reward, next_obs, terminated = batch()
    td = TensorDict({"observation": obs, "action": action,
                     "next": {"observation": next_obs, "reward": reward, "done": terminated,
                              "terminated": terminated}}, [len(obs)])
    torch.manual_seed(7)
    ref, ref_grads = losses_and_grads(loss, loss(td))
    torch.manual_seed(7)
    got, got_grads = losses_and_grads(loss, FusedSACLoss(loss, gamma=0.99)(obs, action, reward, next_obs, terminated))
    for k in KEYS:
        assert got[k] == pytest.approx(ref[k], rel=1e-5, abs=1e-6), k
    assert ref["loss_alpha"] != 0.0 or log_alpha == 0.0  # the entropy term is exercised
    for r, g in zip(ref_grads, got_grads):
        torch.testing.assert_close(g, r, rtol=1e-4, atol=1e-6)


def test_fused_loss_bootstraps_only_through_non_terminal_transitions():
    loss = make_loss(0.0)
    obs, action, reward, next_obs, _ = batch()
    fused = FusedSACLoss(loss, gamma=0.99)
    all_terminal = torch.ones(len(obs), 1, dtype=torch.bool)
    torch.manual_seed(3)
    out = fused(obs, action, reward, next_obs, all_terminal)
    # with every transition terminal the target is the reward alone, whatever the next state
    torch.manual_seed(3)
    moved = fused(obs, action, reward, next_obs + 5.0, all_terminal)
    assert float(out["loss_qvalue"].detach()) == pytest.approx(float(moved["loss_qvalue"].detach()), rel=1e-6)
    torch.manual_seed(3)
    live = fused(obs, action, reward, next_obs + 5.0, ~all_terminal)
    assert float(live["loss_qvalue"].detach()) != pytest.approx(float(out["loss_qvalue"].detach()), rel=1e-3)


def test_fused_loss_refuses_what_it_does_not_implement():
    loss = SACLoss(make_actor(16, 2, [8]), make_qvalue(16, 2, [8]), num_qvalue_nets=2, loss_function="smooth_l1",
                   action_spec=Bounded(-1.0, 1.0, (2,)))
    with pytest.raises(ValueError, match="smooth_l1"):
        FusedSACLoss(loss, gamma=0.99)


def test_bf16_hidden_products_stay_close_to_float32():
    # the [256, 256] layers of the real networks, where bfloat16 is used
    torch.manual_seed(0)
    loss = SACLoss(make_actor(16, 2, [256, 256]), make_qvalue(16, 2, [256, 256]), num_qvalue_nets=2,
                   loss_function="l2", action_spec=Bounded(-1.0, 1.0, (2,)), alpha_init=1.0, target_entropy="auto")
    loss.make_value_estimator(gamma=0.99)
    SoftUpdate(loss, tau=0.005)
    obs, action, reward, next_obs, terminated = batch(256)
    results = {}
    for precision in ("fp32", "bf16"):
        torch.manual_seed(7)
        results[precision] = losses_and_grads(loss, FusedSACLoss(loss, 0.99, precision)(obs, action, reward, next_obs, terminated))
    (ref, ref_grads), (got, got_grads) = results["fp32"], results["bf16"]
    for k in KEYS:
        assert got[k] == pytest.approx(ref[k], rel=1e-2, abs=1e-3), k
    errors = [float((g - r).norm() / r.norm()) for r, g in zip(ref_grads, got_grads) if r.norm() > 0]
    assert max(errors) < 0.1 and 0 < np.median(errors) < 0.05, errors  # close, and really computed in bf16
    with pytest.raises(ValueError, match="train.precision='fp16' is not allowed"):
        FusedSACLoss(loss, 0.99, "fp16")
