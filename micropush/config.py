"""Composing the project's Hydra config outside an entry point (tests, benchmarks, notebooks)."""

from __future__ import annotations

import re
from functools import lru_cache
from pathlib import Path
from typing import Any

from omegaconf import DictConfig, OmegaConf, open_dict

from micropush.schema import TrainSchema, register

CONF_DIR = str(Path(__file__).resolve().parent.parent / "conf")
register()  # the schemas the YAML files name (schema/...), for whoever composes CONF_DIR


def compose_config(overrides: list[str] | tuple[str, ...] = ()) -> DictConfig:
    """The composed config of `python -m micropush.run <overrides>` (without Hydra's own node)."""
    from hydra import compose, initialize_config_dir

    with initialize_config_dir(config_dir=CONF_DIR, version_base="1.3"):
        return compose(config_name="config", overrides=list(overrides))


def compose_run(overrides: list[str] | tuple[str, ...] = ()) -> tuple[DictConfig, dict]:
    """The composed config of `python -m micropush.run <overrides>` and its group choices (Hydra's
    runtime.choices, in its order), for entries that label rows as a run does (the rig emulator)."""
    from hydra import compose, initialize_config_dir
    from hydra.core.hydra_config import HydraConfig

    with initialize_config_dir(config_dir=CONF_DIR, version_base="1.3"):
        cfg = compose(config_name="config", overrides=list(overrides), return_hydra_config=True)
    choices = dict(cfg.hydra.runtime.choices)
    hc = HydraConfig.instance()
    before = hc.cfg
    hc.set_config(cfg)  # for the ${hydra:...} values (train.dir), resolved now
    try:
        with open_dict(cfg):
            del cfg["hydra"]
        OmegaConf.resolve(cfg)
    finally:
        hc.cfg = before  # no Hydra job is running: leave no trace of one
    return cfg, choices


@lru_cache(maxsize=None)
def _option_node(group: str, option: str | None) -> DictConfig:
    node = compose_config([] if option is None else [f"{group}={option}"])[group]
    OmegaConf.set_readonly(node, True)
    return node


def option_node(group: str, option: str | None = None) -> DictConfig:
    """The node `group=option` composes to (None: the group's default option; read-only), also from
    inside a running Hydra app (a job that builds another option of a group: the training's
    validation curves)."""
    from hydra.core.global_hydra import GlobalHydra

    if GlobalHydra.instance().is_initialized():
        from hydra import compose

        node = compose(config_name="config", overrides=[] if option is None else [f"{group}={option}"])[group]
        OmegaConf.set_readonly(node, True)
        return node
    return _option_node(group, option)


def option_values(group: str, option: str | None = None) -> dict:
    """The values `group=option` sets (None: the group's default option), resolved, as plain data."""
    return OmegaConf.to_container(option_node(group, option), resolve=True)


@lru_cache(maxsize=None)
def nominal():
    """What a controller believes of the shipped plant (`micropush.build.nominal_model` of the
    default config): a `micropush.control.model.NominalModel`."""
    from micropush.build import nominal_model

    return nominal_model(compose_config())


def make(group: str, option: str | None = None, /, **kwargs: Any) -> Any:
    """The object that `group=option` configures (None: the group's default option), built from
    its YAML with `kwargs` replacing or adding constructor arguments. Constructors hold no values of
    their own: this is how code outside a run (tests, benchmarks, notebooks) gets the shipped ones.
    A controller gets the shipped nominal model unless `model` is given; a simulator's `flow` may
    be a flow option's name.

        make("simulator", flow="poiseuille", position_noise=0.0)
        make("task", simulator=sim, waypoints=make("curve", "clover"), max_steps=400)
        make("controller", "mpc", horizon=4)
    """
    from hydra.utils import instantiate

    if group == "controller":
        kwargs.setdefault("model", nominal())
    if group == "simulator" and isinstance(kwargs.get("flow"), str):
        kwargs["flow"] = make("flow", kwargs["flow"])
    node = option_node(group, option)
    missing = {k: kwargs.pop(k) for k in list(kwargs) if k in node and OmegaConf.is_missing(node, k)}
    if missing:  # a value the option leaves to the user (a file curve's path)
        node = OmegaConf.merge(node, missing)
    return instantiate(node, _partial_=True)(**kwargs)


def train_config(preset: str = "sac", **values) -> TrainSchema:
    """The `train=<preset>` settings as a `TrainSchema`, with `values` replacing fields."""
    node = compose_config([f"train={preset}", "train.dir=runs/train/unnamed"]).train
    for k, v in values.items():
        node[k] = v
    return OmegaConf.to_object(node)


def one_line(e: BaseException) -> str:
    """Hydra's composition errors span several lines; keep the informative ones on one."""
    missing = re.search(r"Could not find '([^']+)'", str(e))
    options = getattr(e, "options", None)
    if missing and options is not None:
        group, _, option = missing.group(1).rpartition("/")
        return f"{group}={option} is not allowed: no such option (allowed: {', '.join(options)})"
    lines = [s.strip() for s in str(e).splitlines() if s.strip()]
    if e.__cause__ is not None:
        lines += [s.strip() for s in str(e.__cause__).splitlines() if s.strip()]
    skip = ("full_key", "object_type", "reference_type", "To append", "Available options")
    return " ".join(line for line in lines if not line.startswith(skip))


def flatten(tree: Any, prefix: str = "") -> dict[str, Any]:
    """Nested dict/list config -> {dotted.key: scalar}; lists become strings, `_target_` is dropped."""
    out: dict[str, Any] = {}
    if isinstance(tree, dict):
        for k, v in tree.items():
            if k == "_target_":
                continue
            out.update(flatten(v, f"{prefix}{k}."))
    elif isinstance(tree, (list, tuple)):
        out[prefix[:-1]] = str(list(tree))
    else:
        out[prefix[:-1]] = tree
    return out
