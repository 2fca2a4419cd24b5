"""The training's parts built from a composed config: the environment (TorchRL's, which the
Gymnasium wrapper wraps too) and the paired validation. Used by the training job
(micropush.jobs.train), micropush.learn.gym_env and tests."""

from __future__ import annotations

from hydra.utils import instantiate
from omegaconf import DictConfig, OmegaConf

from micropush.build import build_nominal_mpc, build_task, nominal_model
from micropush.config import option_node
from micropush.learn.env import ResidualPushEnv
from micropush.learn.reward import RewardWeights
from micropush.learn.validation import Cell, Validation


def make_env(cfg: DictConfig, randomize: bool = True, seed: int = 0) -> ResidualPushEnv:
    """The training environment (TorchRL's; `micropush.learn.gym_env` wraps the same): randomised
    resets (`randomize`), the plant drawn from `train.randomize` at each; `seed` starts its stream
    of episode seeds (the trainer reseeds it from train.seed)."""
    ranges = OmegaConf.to_container(cfg.train.randomize, resolve=True)
    ctl = cfg.controller
    return ResidualPushEnv(build_task(cfg, randomize=randomize, plant_ranges=ranges), build_nominal_mpc(cfg), ctl.alpha,
                           weights=instantiate(cfg.reward), seed=seed, gate=ctl.gate, observe_flow=ctl.observe_flow)


def make_validation(cfg: DictConfig, weights: RewardWeights) -> Validation:
    """`train.validation` built: per cell a task on its curve (curve=<name> as shipped) at
    its flow scale, evaluation resets and no plant randomisation, and the nominal MPC."""
    v = cfg.train.validation
    cells = []
    for cell in v.cells:
        plant = OmegaConf.merge(cfg, {"flow": {"scale": float(cell.flow_scale)}})  # a new config: cfg is never written
        task = build_task(plant, curve=option_node("curve", cell.curve))
        cells.append(Cell(f"{cell.curve}_{cell.flow_scale:g}", task, build_nominal_mpc(plant)))
    model = nominal_model(cfg)
    return Validation(cells, range(v.seed, v.seed + v.episodes), cfg.controller.alpha, cfg.controller.gate,
                      cfg.controller.observe_flow, weights, model.v_max, seed=cfg.train.seed, n_resamples=v.n_resamples)
