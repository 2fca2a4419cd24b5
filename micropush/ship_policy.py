"""Ship a finished training's policy into the package, where `controller.policy=<name>` finds it.

    python -m micropush.ship_policy runs/train/resrl_clover_a015_s0
    python -m micropush.ship_policy runs/train/stress_a030_s0
    python -m micropush.ship_policy --contender stress_a030_s2 stress_a030_nogate_s0
    python -m micropush.ship_policy --contender

A trained run has one name: its train.dir's (runs/train/NAME), its sweep job's and its shipped
policy's. Copies TRAIN_DIR/policy.pt and its sidecar policy.json into micropush/policies/NAME/. A training
writes policy.pt at every checkpoint, so a policy.pt alone does not mean the training is done:
a policy whose sidecar's `steps` is below its `config.train.total_steps` is refused, as is a
file that does not load as weights, each in one line.

With --contender, a stress-trained run is shipped under its one name: variant V's run is named
`stress_V`, which is its train.dir (runs/train/stress_V), its contender (conf/contender/stress_V.yaml)
and the policy that contender runs. With no contender named, every stress contender is shipped; one
whose training has no finished policy here keeps the copy already shipped.
"""

from __future__ import annotations

import argparse
import filecmp
import re
import shutil
import sys
from pathlib import Path

from micropush.atomic import atomic
from micropush.control.policy_file import SHIPPED, PolicyFileError, load_policy, read_sidecar, sidecar_path

NAME = re.compile(r"[a-z0-9_]+")


class ShipError(ValueError):
    """A policy that cannot be shipped; the message is one line."""


def ship(train_dir: str | Path, root: Path = SHIPPED) -> Path:
    """Copy a finished training's policy.pt and policy.json into root/<its train.dir's name>/ (the
    run's one name); returns that folder."""
    name = Path(train_dir).name
    if not NAME.fullmatch(name):
        raise ShipError(f"train_dir={str(train_dir)!r} is not allowed: its name {name!r} is the shipped policy's, "
                        "lower-case letters, digits and _")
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


def stress_contenders() -> list[str]:
    """The stress-eval contenders (conf/contender/stress_*.yaml), sorted."""
    from micropush.config import CONF_DIR

    return sorted(p.stem for p in (Path(CONF_DIR) / "contender").glob("stress_*.yaml"))


def contender_policy(contender: str) -> tuple[Path, str]:
    """(train.dir, controller.policy) of a stress contender, as `+contender=<contender>` composes them."""
    from micropush.config import compose_config

    allowed = stress_contenders()
    if contender not in allowed:
        raise ShipError(f"contender={contender!r} is not allowed: the stress contenders are {', '.join(allowed)}")
    cfg = compose_config([f"+contender={contender}"])
    return Path(cfg.train.dir), str(cfg.controller.policy)


def contender_target(contender: str) -> tuple[Path, str]:
    """(train.dir, shipped name) of a stress contender: the name is the contender's own, the run's."""
    train_dir, name = contender_policy(contender)
    if name != contender or train_dir.name != contender:
        raise ShipError(f"contender={contender!r} runs controller.policy={name!r} from train.dir={str(train_dir)!r}: "
                        f"a trained run has one name (set controller.policy: {contender} and train.dir: "
                        f"runs/train/{contender})")
    return train_dir, name


def ship_contender(contender: str, root: Path = SHIPPED, keep_shipped: bool = False) -> str:
    """Ship one stress contender's training; returns the line to print. With keep_shipped, a
    training with no finished policy here keeps the copy already shipped (no error)."""
    train_dir, name = contender_target(contender)
    shipped = Path(root) / name / "policy.pt"
    src = train_dir / "policy.pt"
    pairs = [(src, shipped), (sidecar_path(src), sidecar_path(shipped))]
    if all(a.is_file() and b.is_file() and filecmp.cmp(a, b, shallow=False) for a, b in pairs):
        return f"{contender}: {name} is already the shipped copy of {src}"
    try:
        dest = ship(train_dir, root)
    except ShipError as e:
        if keep_shipped and shipped.is_file():
            return f"{contender}: kept the shipped {name} ({e})"
        raise
    return f"{contender}: shipped {src} (step {read_sidecar(dest / 'policy.pt')['steps']}) as {dest}: controller.policy={name}"


def main() -> None:
    p = argparse.ArgumentParser(prog="python -m micropush.ship_policy", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("train_dir", nargs="?", type=Path,
                   help="a finished training's train.dir (holds policy.pt and policy.json), runs/train/NAME: shipped as NAME")
    p.add_argument("--contender", nargs="*", metavar="CONTENDER",
                   help="ship these stress contenders' trainings under the names they run (none named: all that run a shipped name)")
    args = p.parse_args()
    if args.contender is not None:
        if args.train_dir:
            p.error("give either TRAIN_DIR or --contender, not both")
        contenders = args.contender or stress_contenders()  # each runs a shipped name (test_config checks)
        failed = 0
        for c in contenders:
            try:
                print(ship_contender(c, keep_shipped=not args.contender))
            except ShipError as e:
                failed += 1
                print(f"{c}: not shipped: {e}", file=sys.stderr)
        sys.exit(1 if failed else 0)
    if args.train_dir is None:
        p.error("give TRAIN_DIR, or --contender")
    try:
        dest = ship(args.train_dir)
    except ShipError as e:
        p.error(str(e))
    sidecar = read_sidecar(dest / "policy.pt")
    print(f"shipped {args.train_dir / 'policy.pt'} (step {sidecar['steps']}) as {dest}: controller.policy={dest.name}")


if __name__ == "__main__":
    main()
