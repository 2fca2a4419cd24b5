"""Training: SAC hyperparameters, the plant randomisation, the validation, the reward and the logger."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import List, Optional

from omegaconf import MISSING, DictConfig

from micropush.schema.fields import ConfigError, _check_value, _v
from micropush.schema.plant import PlantRangesSchema

VALIDATION_CURVES = ["circle", "clover", "square", "ellipse", "lemniscate", "rose", "rounded_polygon"]


# --------------------------------------------------------------------------- training
@dataclass
class ValidationCellSchema:
    """One fixed validation condition: a built-in curve at its defaults and a flow scale."""

    curve: str = _v(choices=VALIDATION_CURVES)
    flow_scale: float = _v(ge=0)


@dataclass
class ValidationSchema:
    """train.validation: the policy paired against the MPC alone (micropush.learn.validation)."""

    every: int = _v(ge=1, le=1_000_000_000, unit="env steps")
    seed: int = _v(ge=20, lt=2**31 - 1000)  # the test seeds 0-19 are never validated on
    episodes: int = _v(ge=2, le=1000)
    n_resamples: int = _v(ge=100, le=100000)
    cells: List[ValidationCellSchema] = MISSING

    @staticmethod
    def cross_check(node: DictConfig, key: str) -> None:
        if len(node.cells) == 0:
            raise ConfigError(f"{key}.cells=[] is not allowed: must list at least one {{curve, flow_scale}}")
        for i, cell in enumerate(node.cells):
            for f in dataclasses.fields(ValidationCellSchema):
                _check_value(f"{key}.cells[{i}].{f.name}", cell[f.name], f.metadata)


@dataclass
class TrainSchema:
    total_steps: int = _v(ge=1, le=1_000_000_000)
    learning_starts: int = _v(ge=0, le=1_000_000_000)
    warmup: str = _v(choices=["uniform", "base"])
    batch_size: int = _v(ge=1, le=65536)
    buffer_size: int = _v(ge=1, le=100_000_000)
    gamma: float = _v(ge=0, le=1)
    tau: float = _v(gt=0, le=1)
    lr: float = _v(gt=0)
    updates_per_step: int = _v(ge=0, le=1000)
    update_every: int = _v(ge=1, le=1_000_000, unit="env steps")
    hidden: List[int] = _v(ge=1, le=8192)
    critic_layernorm: bool = MISSING
    validation: ValidationSchema = MISSING
    checkpoint_every: int = _v(ge=1, le=1_000_000_000)
    reward_norm: bool = MISSING
    loss: str = _v(choices=["fused", "torchrl"])
    precision: str = _v(choices=["fp32", "bf16"])
    threads: int = _v(ge=1, le=256)
    seed: int = _v(ge=0, lt=2**31)
    resume: bool = MISSING
    progress: bool = MISSING
    final_eval: bool = MISSING
    dir: str = MISSING
    randomize: PlantRangesSchema = MISSING


# --------------------------------------------------------------------------- reward
@dataclass
class RewardSchema:
    _target_: str = "micropush.learn.reward.RewardWeights"
    progress: float = _v(ge=0, unit="per px")
    waypoint: float = _v(ge=0, unit="per waypoint")
    track: float = _v(ge=0, unit="per px")
    time: float = _v(ge=0, unit="per step")
    residual: float = _v(ge=0)
    residual_smooth: float = _v(ge=0)
    success: float = _v(ge=0)
    failure: float = _v(ge=0)


# --------------------------------------------------------------------------- logger
@dataclass
class NoLoggerSchema:
    _target_: Optional[str] = None


@dataclass
class CSVLoggerSchema:
    _target_: str = "micropush.loggers.CSVLogger"
    exp_name: str = MISSING                 # the folder under log_dir
    log_dir: Optional[str] = None           # None: the run's directory (a training's train.dir)


@dataclass
class TensorboardLoggerSchema:
    _target_: str = "torchrl.record.loggers.tensorboard.TensorboardLogger"
    exp_name: Optional[str] = None          # None: the run directory's name
    log_dir: str = MISSING


@dataclass
class MLflowLoggerSchema:
    _target_: str = "torchrl.record.loggers.mlflow.MLFlowLogger"
    exp_name: str = MISSING                 # the MLflow experiment; each run is named for its directory
    tracking_uri: str = MISSING
    artifact_location: Optional[str] = None
