"""The studies' groups: stress, variant, contender, and the evaluation."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from omegaconf import MISSING, DictConfig, OmegaConf

from micropush.schema.fields import ConfigError, _v

# --------------------------------------------------------------------------- stress
STRESS_AXES = ("nominal", "flow_scale", "constant_flow", "turning_flow", "latency", "gain", "noise", "cell_radius",
               "friction")


@dataclass
class StressSchema:
    """Which stress a row ran under: the robustness and stress studies' axis and its level (the
    stress's own unit: x the flow, px/s, steps, px, x nominal); the plant values it changes are
    set by its group file, and checked by their own schemas."""
    axis: str = _v(choices=STRESS_AXES)
    level: float = _v()


# --------------------------------------------------------------------------- variant, contender
@dataclass
class VariantSchema:
    """A stress-trained run (conf/variant/<name>.yaml, experiment=stress_training). A trained run has
    one name, `stress_<name>`: its train.dir is runs/train/stress_<name>, and its contender
    (conf/contender/stress_<name>.yaml) runs the policy shipped under that name."""
    name: str = _v()    # the file's name: lower-case letters, digits and _
    about: str = _v()   # what the run changes, in a line

    @staticmethod
    def cross_check(node: DictConfig, key: str) -> None:
        _check_name(node, key)


@dataclass
class ContenderSchema:
    """A controller of the stress study (conf/contender/<name>.yaml): a classical one, or a
    variant's trained run from its shipped copy (then its name is the run's, stress_<variant>).
    Its method is its name without a training-seed suffix (stress_a030_s2 -> stress_a030); the runs
    of one method share its `label` and `order`."""
    name: str = _v()
    about: str = _v()
    label: str = _v()             # how the stress study's tables and figures name its method
    order: int = _v(ge=0, le=10_000)  # its method's place in them, and so its colour

    @staticmethod
    def cross_check(node: DictConfig, key: str) -> None:
        _check_name(node, key)


@dataclass
class PerceptionSchema:
    """A cell of the perception studies (conf/perception/<name>.yaml): what the controller sees
    (state, or a camera at a frame rate and latency) or a camera's optics varied one at a time."""
    name: str = _v()
    about: str = _v()

    @staticmethod
    def cross_check(node: DictConfig, key: str) -> None:
        _check_name(node, key)


@dataclass
class RecipeSchema:
    """A controller of the calibration study (conf/recipe/<name>.yaml): which controller, on which
    plant, believing which plant (`belief`: a simulator config, whose values its model takes)."""
    name: str = _v()
    about: str = _v()
    belief: Any = None

    @staticmethod
    def cross_check(node: DictConfig, key: str) -> None:
        _check_name(node, key)


def _check_name(node: DictConfig, key: str) -> None:
    import re

    if not re.fullmatch(r"[a-z0-9_]+", str(node.name)):
        raise ConfigError(f"{key}.name={node.name!r} is not allowed: must be lower-case letters, digits and _")


def trained_run_name(variant: str) -> str:
    """The one name of a variant's trained run: its train.dir's, its contender's and its policy's."""
    return f"stress_{variant}"


def check_trained_run(cfg: DictConfig) -> None:
    """A variant's run keeps its one name: train.dir, and the contender and the policy it runs."""
    variant = cfg.get("variant")
    if not isinstance(variant, DictConfig) or OmegaConf.get_type(variant) is not VariantSchema:
        return
    run = trained_run_name(variant.name)
    if cfg.train.dir != f"runs/train/{run}":
        raise ConfigError(f"train.dir={cfg.train.dir!r} is not allowed with variant {variant.name}: its run is "
                          f"named {run} (train.dir runs/train/{run})")
    contender = cfg.get("contender")
    if isinstance(contender, DictConfig) and OmegaConf.get_type(contender) is ContenderSchema:
        for key, value in (("contender.name", contender.name), ("controller.policy", cfg.controller.policy)):
            if value != run:
                raise ConfigError(f"{key}={value!r} is not allowed with variant {variant.name}: its run is named {run}")


# --------------------------------------------------------------------------- eval
@dataclass
class EvalSchema:
    episodes: int = _v(ge=1, le=1_000_000)
    seed: int = _v(ge=0, lt=2**31)
    workers: int = _v(ge=1, le=256)
    trace: bool = MISSING
    progress: bool = MISSING
    resume: bool = MISSING
