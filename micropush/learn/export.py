"""Export the policy of a training checkpoint, to evaluate a run that has not finished.

    python -m micropush.learn.export runs/train/clover_alpha0.15_seed0 [--out snapshot.pt]
    python -m micropush.run controller=resrl controller.policy=snapshot.pt

Writes a policy.pt of the same format as a finished run's (frozen normaliser and actor), and a
sidecar .json that says which checkpoint and step it came from and the checkpoint's last
evaluation row. The checkpoint is only read.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import torch

from micropush.learn import checkpoint
from micropush.learn.networks import ResidualPolicy

_PREFIX = "actor_network_params.module.0.module.0."  # SACLoss's copy of the actor MLP


def export_checkpoint(run_dir: Path, out: Path) -> dict:
    """Write `out` (policy.pt format) and its sidecar from `run_dir`/checkpoint; returns the sidecar."""
    run_dir = Path(run_dir)
    state = checkpoint.load(run_dir / "checkpoint")
    if state is None:
        raise FileNotFoundError(f"{run_dir}: no checkpoint/state.pt (expected a train.dir of mode=train)")
    mlp = {k[len(_PREFIX):]: v for k, v in state["loss"].items() if k.startswith(_PREFIX)}
    weights = [mlp[k] for k in sorted((k for k in mlp if k.endswith("weight")), key=lambda k: int(k.split(".")[0]))]
    obs_dim, hidden = weights[0].shape[1], [w.shape[0] for w in weights[:-1]]
    policy = ResidualPolicy(obs_dim, weights[-1].shape[0] // 2, hidden)
    policy.mlp.load_state_dict(mlp)
    policy.obs_mean.copy_(torch.as_tensor(state["obs_norm"]["mean"], dtype=torch.float64))
    policy.obs_var.copy_(torch.as_tensor(state["obs_norm"]["var"], dtype=torch.float64))
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    torch.save({"state_dict": policy.state_dict(), "hidden": hidden, "obs_dim": obs_dim}, out)
    sidecar = {"source": str(run_dir / "checkpoint"), "finished": False, "steps": state["step"],
               "updates": state["updates"], "episodes": state["episodes"], "segments": state.get("segments"),
               "wall_s": state.get("wall_s"), "wall_from_step": state.get("wall_from_step"),
               "last_eval": state["log"][-1] if state["log"] else None}
    out.with_suffix(".json").write_text(json.dumps(sidecar, indent=2, default=str))
    return sidecar


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("run_dir", type=Path, help="a training run's train.dir (holds checkpoint/)")
    p.add_argument("--out", type=Path, default=None, help="default: RUN_DIR/snapshot_step<N>.pt")
    args = p.parse_args()
    state = checkpoint.load(args.run_dir / "checkpoint")
    if state is None:
        p.error(f"run_dir={str(args.run_dir)!r} holds no checkpoint/state.pt")
    out = args.out or args.run_dir / f"snapshot_step{state['step']}.pt"
    sidecar = export_checkpoint(args.run_dir, out)
    print(f"wrote {out} (step {sidecar['steps']})")


if __name__ == "__main__":
    main()
