"""Export the policy of a training checkpoint, to evaluate a run that has not finished.

    python -m micropush.learn.export runs/train/resrl_clover_a015_s0 [--out snapshot.pt]
    python -m micropush.run controller=resrl controller.policy=snapshot.pt

Writes a policy.pt of the same format as a finished run's (frozen normaliser and actor), and a
sidecar .json that says which checkpoint and step it came from and the checkpoint's last
evaluation row, with the training's config and commit (from RUN_DIR/policy.json, which the
training writes at every checkpoint): so result rows of the snapshot say "265k of 500k". The
checkpoint is only read.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from micropush.control.policy_file import ResidualPolicy, read_sidecar, save_policy
from micropush.learn import checkpoint

_PREFIX = "actor_network_params.module.0.module.0."  # SACLoss's copy of the actor MLP


def export_checkpoint(run_dir: Path, out: Path | None = None) -> tuple[Path, dict]:
    """Write `out` (policy.pt format; default RUN_DIR/snapshot_step<N>.pt) and its sidecar from
    `run_dir`/checkpoint; returns the path and the sidecar."""
    run_dir = Path(run_dir)
    state = checkpoint.load(run_dir / "checkpoint")
    if state is None:
        raise FileNotFoundError(f"run_dir={str(run_dir)!r} holds no checkpoint/state.pt (expected a train.dir of mode=train)")
    mlp = {k[len(_PREFIX):]: v for k, v in state["loss"].items() if k.startswith(_PREFIX)}
    hidden = [w.shape[0] for k, w in sorted(mlp.items(), key=lambda kv: int(kv[0].split(".")[0]))
              if k.endswith("weight")][:-1]
    policy = ResidualPolicy.from_mlp_state(mlp, state["obs_norm"]["mean"], state["obs_norm"]["var"], hidden)
    out = Path(out) if out is not None else run_dir / f"snapshot_step{state['step']}.pt"
    # the config (total_steps, alpha, gate, ...) is not in the checkpoint: the training's own sidecar has it
    trained = read_sidecar(run_dir / "policy.pt") or {}
    sidecar = {**{k: trained[k] for k in ("config", "commit", "command") if k in trained},
               "source": str(run_dir / "checkpoint"), "finished": False, "steps": state["step"],
               "updates": state["updates"], "episodes": state["episodes"], "segments": state["segments"],
               "wall_s": state["wall_s"], "cpu_s": state["cpu_s"],
               "last_eval": state["log"][-1] if state["log"] else None}
    save_policy(policy, out, sidecar)
    return out, sidecar


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("run_dir", type=Path, help="a training run's train.dir (holds checkpoint/)")
    p.add_argument("--out", type=Path, default=None, help="default: RUN_DIR/snapshot_step<N>.pt")
    args = p.parse_args()
    try:
        out, sidecar = export_checkpoint(args.run_dir, args.out)
    except (FileNotFoundError, checkpoint.FormatError) as e:
        p.error(str(e))
    print(f"wrote {out} (step {sidecar['steps']})")


if __name__ == "__main__":
    main()
