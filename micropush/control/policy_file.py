"""The residual policy's file format: `policy.pt` (weights) and `policy.json` (its sidecar).

One module reads and writes both. `policy.pt` is data, not code: a dict of tensors, ints and
strings (`state_dict`, `hidden`, `obs_dim`), loaded with `torch.load(weights_only=True)`, so a
policy from someone else cannot run code when it is loaded. The sidecar records how the policy was
made (config, commit, command, steps, wall time, evaluations). Of the learning stack only torch is
imported here: a
policy is evaluated without TorchRL.
"""

from __future__ import annotations

import json
import os
from collections.abc import Sequence
from pathlib import Path

import numpy as np
import torch
from torch import nn

from micropush.atomic import atomic

SHIPPED = Path(__file__).resolve().parent.parent / "policies"
FORMAT_KEYS = ("state_dict", "hidden", "obs_dim")


class PolicyFileError(ValueError):
    """A policy file that cannot be used; the message is one line naming the file."""


class ResidualPolicy(nn.Module):
    """The deployed policy: frozen observation normaliser, actor MLP, a = tanh(loc) in [-1, 1]^2.

    The MLP (Linear-ReLU-...-Linear, output [loc, scale-parameter]) has the layout of TorchRL's
    `MLP`, so the actor trained in `micropush.learn` loads into it key for key.
    """

    def __init__(self, obs_dim: int, act_dim: int, hidden: Sequence[int], clip: float = 10.0, eps: float = 1e-8):
        super().__init__()
        self.hidden = [int(h) for h in hidden]
        self.register_buffer("obs_mean", torch.zeros(obs_dim, dtype=torch.float64))
        self.register_buffer("obs_var", torch.ones(obs_dim, dtype=torch.float64))
        self.clip, self.eps = clip, eps  # the normalised observation is clipped to +-clip
        layers: list[nn.Module] = []
        sizes = [obs_dim, *self.hidden]
        for a, b in zip(sizes[:-1], sizes[1:]):
            layers += [nn.Linear(a, b), nn.ReLU()]
        layers.append(nn.Linear(sizes[-1], 2 * act_dim))
        self.mlp = nn.Sequential(*layers)
        self.act_dim = act_dim

    def normalize(self, obs: torch.Tensor) -> torch.Tensor:
        z = (obs.double() - self.obs_mean) / torch.sqrt(self.obs_var + self.eps)
        return z.clamp(-self.clip, self.clip).float()

    @torch.no_grad()
    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        return torch.tanh(self.mlp(self.normalize(obs))[..., : self.act_dim])

    @classmethod
    def from_mlp_state(cls, mlp_state: dict, obs_mean, obs_var, hidden: Sequence[int]) -> "ResidualPolicy":
        """From the actor MLP's state dict (loc and scale heads) and the normaliser's statistics."""
        last = max((k for k in mlp_state if k.endswith("weight")), key=lambda k: int(k.split(".")[0]))
        policy = cls(len(obs_mean), mlp_state[last].shape[0] // 2, hidden)
        policy.mlp.load_state_dict(mlp_state)
        policy.obs_mean.copy_(torch.as_tensor(obs_mean, dtype=torch.float64))
        policy.obs_var.copy_(torch.as_tensor(obs_var, dtype=torch.float64))
        return policy


class NumpyPolicy:
    """The same deterministic policy as a `ResidualPolicy`, evaluated with numpy on one observation
    (float64 normalisation, float32 layers, as torch does): no torch call on the control path.
    Equal to the torch forward within float32 rounding (a test bounds it at 1e-5)."""

    def __init__(self, policy: ResidualPolicy):
        self.mean = policy.obs_mean.detach().numpy().astype(np.float64)
        self.inv_std = 1.0 / np.sqrt(policy.obs_var.detach().numpy().astype(np.float64) + policy.eps)
        self.clip = float(policy.clip)
        linears = [m for m in policy.mlp if isinstance(m, nn.Linear)]
        self.layers = [(m.weight.detach().numpy().astype(np.float32).copy(), m.bias.detach().numpy().astype(np.float32).copy())
                       for m in linears]
        self.act_dim = policy.act_dim

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        x = np.clip((np.asarray(obs, dtype=np.float64) - self.mean) * self.inv_std, -self.clip, self.clip).astype(np.float32)
        last = len(self.layers) - 1
        for i, (w, b) in enumerate(self.layers):
            x = w @ x + b
            if i < last:
                np.maximum(x, 0.0, out=x)
        return np.tanh(x[: self.act_dim]).astype(np.float64)


def save_policy(policy: ResidualPolicy, path: str | os.PathLike, sidecar: dict | None = None) -> Path:
    """Write `path` (policy.pt) and, if given, its sidecar `path`.json, each atomically."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    blob = {"state_dict": policy.state_dict(), "hidden": list(policy.hidden), "obs_dim": int(len(policy.obs_mean))}
    atomic(path, lambda tmp: torch.save(blob, tmp))
    if sidecar is not None:
        write_sidecar(path, sidecar)
    return path


def load_policy(path: str | os.PathLike) -> ResidualPolicy:
    """Read a policy.pt (weights only: no code in the file runs); one-line PolicyFileError if the
    file is not one."""
    path = Path(path)
    expected = "a policy.pt written by mode=train or micropush.learn.export (a dict with state_dict, hidden, obs_dim)"
    try:
        blob = torch.load(path, weights_only=True, map_location="cpu")
    except Exception as e:  # noqa: BLE001 - any unreadable or unsafe file gets the same one line
        reason = str(e).strip().splitlines()[0] if str(e).strip() else type(e).__name__
        raise PolicyFileError(f"controller.policy={str(path)!r} is not a policy file: cannot be read as weights "
                              f"({reason[:120]}); expected {expected}") from None
    if not isinstance(blob, dict) or any(k not in blob for k in FORMAT_KEYS):
        raise PolicyFileError(f"controller.policy={str(path)!r} is not a policy file: expected {expected}")
    check_shape_record(path, blob)
    try:
        policy = ResidualPolicy(int(blob["obs_dim"]), 2, blob["hidden"])
        policy.load_state_dict(blob["state_dict"])
    except (RuntimeError, TypeError, ValueError) as e:
        # torch's message puts its detail on the lines after a heading that ends in a colon
        detail = " ".join(line.strip() for line in str(e).strip().splitlines() if line.strip())
        raise PolicyFileError(f"controller.policy={str(path)!r} does not match its own shape record "
                              f"(obs_dim={blob.get('obs_dim')}, hidden={blob.get('hidden')}): {detail[:300]}") from None
    bad = [name for name, t in policy.state_dict().items() if t.is_floating_point() and not torch.isfinite(t).all()]
    if bad:
        raise PolicyFileError(f"controller.policy={str(path)!r} is not allowed: its {', '.join(bad[:3])} "
                              "hold values that are not finite (NaN or inf)")
    policy.eval()
    return policy


MAX_LAYERS, MAX_WIDTH, MAX_OBS = 8, 4096, 64


def check_shape_record(path: Path, blob: dict) -> None:
    """The file's shape record (obs_dim, hidden) bounded and agreeing with the size of its weights,
    before anything of that shape is allocated (a record alone could ask for gigabytes)."""
    hidden, obs = blob["hidden"], blob["obs_dim"]
    ok = (isinstance(hidden, (list, tuple)) and 1 <= len(hidden) <= MAX_LAYERS
          and all(isinstance(h, int) and not isinstance(h, bool) and 1 <= h <= MAX_WIDTH for h in hidden)
          and isinstance(obs, int) and not isinstance(obs, bool) and 1 <= obs <= MAX_OBS)
    if not ok:
        raise PolicyFileError(f"controller.policy={str(path)!r} is not allowed: its shape record (obs_dim={obs!r}, "
                              f"hidden={hidden!r}) must be 1-{MAX_OBS} inputs and 1-{MAX_LAYERS} layers of 1-{MAX_WIDTH}")
    sizes = [obs, *hidden, 4]  # the head: loc and scale of a 2-d action
    implied = sum(a * b + b for a, b in zip(sizes[:-1], sizes[1:]))
    state = blob["state_dict"]
    held = sum(t.numel() for k, t in state.items() if k.startswith("mlp.")) if isinstance(state, dict) else -1
    if held != implied:
        raise PolicyFileError(f"controller.policy={str(path)!r} does not match its own shape record (obs_dim={obs}, "
                              f"hidden={list(hidden)}): size mismatch, the record implies {implied} weights and the "
                              f"file holds {held}")


def resolve_policy(policy: str) -> Path:
    """A path to a policy.pt, or the name of a policy shipped in micropush/policies/<name>/."""
    shipped = sorted(p.parent.name for p in SHIPPED.glob("*/policy.pt"))
    path = Path(policy)
    if not path.suffix and path.parent == Path("."):  # a bare name: a shipped policy
        candidate = SHIPPED / policy / "policy.pt"
        if candidate.exists():
            return candidate
        raise FileNotFoundError(f"controller.policy={policy!r} is not allowed: no shipped policy of that name "
                                f"(shipped: {', '.join(shipped) or 'none'}; or pass the path of a policy.pt)")
    if path.is_dir() and (path / "policy.pt").is_file():  # a training directory
        return path / "policy.pt"
    if path.suffix != ".pt":
        raise FileNotFoundError(f"controller.policy={policy!r} is not allowed: a policy file is a .pt file "
                                f"(shipped names: {', '.join(shipped) or 'none'})")
    if not path.is_file():
        raise FileNotFoundError(f"controller.policy={policy!r} is not allowed: no such file {path} "
                                f"(shipped: {', '.join(shipped) or 'none'}; or pass a policy.pt written by mode=train)")
    return path


def sidecar_path(policy_path: str | os.PathLike) -> Path:
    return Path(policy_path).with_suffix(".json")


def read_sidecar(policy_path: str | os.PathLike) -> dict | None:
    """The sidecar of a policy file (None without one); one-line PolicyFileError naming it if it is
    not a JSON object."""
    p = sidecar_path(policy_path)
    if not p.exists():
        return None
    try:
        sidecar = json.loads(p.read_text())
    except (json.JSONDecodeError, UnicodeDecodeError) as e:
        raise PolicyFileError(f"{str(p)!r} is not a policy sidecar: not JSON ({str(e)[:80]})") from None
    config = sidecar.get("config", {}) if isinstance(sidecar, dict) else None
    if not isinstance(config, dict) or not isinstance(config.get("controller", {}), dict):
        raise PolicyFileError(f"{str(p)!r} is not a policy sidecar: expected a JSON object whose config.controller is "
                              "an object")
    return sidecar


def write_sidecar(policy_path: str | os.PathLike, sidecar: dict) -> Path:
    """The one writer of policy.json (atomic)."""
    p = sidecar_path(policy_path)
    text = json.dumps(sidecar, indent=2, default=str)
    atomic(p, lambda tmp: Path(tmp).write_text(text))
    return p


def update_sidecar(policy_path: str | os.PathLike, **fields) -> dict:
    """Add or replace top-level fields of an existing sidecar."""
    sidecar = read_sidecar(policy_path) or {}
    sidecar.update(fields)
    write_sidecar(policy_path, sidecar)
    return sidecar


def policy_settings(policy_path: str | os.PathLike) -> dict:
    """The residual settings a policy was trained with (gate, observe_flow: bools; nominal: the
    name of the MPC it corrects), from its sidecar; a setting the sidecar does not record is absent
    (then the run's own setting is taken as given)."""
    ctl = (read_sidecar(policy_path) or {}).get("config", {}).get("controller", {})
    for key, kind in (("gate", bool), ("observe_flow", bool), ("nominal", str)):
        if key in ctl and not isinstance(ctl[key], kind):  # "false" would read as True
            raise PolicyFileError(f"{str(sidecar_path(policy_path))!r} is not allowed: its config.controller.{key}="
                                  f"{ctl[key]!r} must be a JSON {'true or false' if kind is bool else 'string'}")
    settings = {k: ctl[k] for k in ("gate", "observe_flow") if k in ctl}
    if ctl.get("nominal") is not None:
        settings["nominal"] = ctl["nominal"]
    return settings


def trained_alpha(policy_path: str | os.PathLike) -> float | None:
    """The alpha a policy was trained with, from its sidecar (None without one)."""
    sidecar = read_sidecar(policy_path) or {}
    alpha = sidecar.get("config", {}).get("controller", {}).get("alpha")
    if alpha is not None and (isinstance(alpha, bool) or not isinstance(alpha, (int, float))):
        raise PolicyFileError(f"{str(sidecar_path(policy_path))!r} is not allowed: its config.controller.alpha={alpha!r} "
                              "must be a number")
    return None if alpha is None else float(alpha)


def policy_columns(policy: str) -> dict:
    """What a result row says about the policy it ran: its training steps, of how many (a policy
    exported at a checkpoint of an unfinished training has steps < total_steps), its commit, and
    the training's seed and protocol (the `train` option it ran with: sac, fast, ...), so that an
    analysis can pool a method's training seeds and name its protocol from the rows alone."""
    try:
        sidecar = read_sidecar(resolve_policy(policy)) or {}
    except (FileNotFoundError, PolicyFileError):
        sidecar = {}
    total = sidecar.get("config", {}).get("train", {}).get("total_steps")
    return {"policy.steps": sidecar.get("steps"), "policy.total_steps": total, "policy.commit": sidecar.get("commit"),
            "policy.seed": sidecar.get("seed"), "policy.protocol": sidecar.get("choices", {}).get("train")}
