"""Ship a finished training's policy into the package, where `controller.policy=<name>` finds it.

    python -m micropush.learn.ship runs/train/clover_alpha0.15_seed0 resrl_clover_a015
    python -m micropush.learn.ship runs/train/stress_a030_s0 resrl_clover_a030_stress

Copies TRAIN_DIR/policy.pt and its sidecar policy.json into micropush/policies/NAME/. A training
writes policy.pt at every checkpoint, so a policy.pt alone does not mean the training is done:
a policy whose sidecar's `steps` is below its `config.train.total_steps` is refused, as is a
file that does not load as weights, each in one line.
"""

from __future__ import annotations

import argparse
import re
import shutil
from pathlib import Path

from micropush.control.policy_file import SHIPPED, PolicyFileError, load_policy, read_sidecar, sidecar_path
from micropush.results import atomic

NAME = re.compile(r"[a-z0-9_]+")


class ShipError(ValueError):
    """A policy that cannot be shipped; the message is one line."""


def ship(train_dir: str | Path, name: str, root: Path = SHIPPED) -> Path:
    """Copy a finished training's policy.pt and policy.json into root/name/; returns that folder."""
    if not NAME.fullmatch(name):
        raise ShipError(f"name={name!r} is not allowed: a shipped policy's name is lower-case letters, digits and _")
    src = Path(train_dir) / "policy.pt"
    if not src.is_file():
        raise ShipError(f"train_dir={str(train_dir)!r} holds no policy.pt: run its training first")
    sidecar = read_sidecar(src) or {}
    steps, total = sidecar.get("steps"), sidecar.get("config", {}).get("train", {}).get("total_steps")
    if steps is None or total is None or steps < total:
        raise ShipError(f"{src} is the policy of step {steps} of {total}: only a finished training's policy is "
                        "shipped (rerun its training command to finish it)")
    try:
        load_policy(src)
    except PolicyFileError as e:
        raise ShipError(str(e)) from None
    dest = Path(root) / name
    for f in (src, sidecar_path(src)):
        atomic(dest / f.name, lambda tmp, f=f: shutil.copyfile(f, tmp))
    return dest


def main() -> None:
    p = argparse.ArgumentParser(prog="python -m micropush.learn.ship", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("train_dir", type=Path, help="a finished training's train.dir (holds policy.pt and policy.json)")
    p.add_argument("name", help="the shipped policy's name (micropush/policies/NAME/)")
    args = p.parse_args()
    try:
        dest = ship(args.train_dir, args.name)
    except ShipError as e:
        p.error(str(e))
    sidecar = read_sidecar(dest / "policy.pt")
    print(f"shipped {args.train_dir / 'policy.pt'} (step {sidecar['steps']}) as {dest}: controller.policy={args.name}")


if __name__ == "__main__":
    main()
