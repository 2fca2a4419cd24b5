"""The training job of `python -m micropush.run mode=train controller=resrl`: SAC for the residual
into `train.dir` (eval.csv, checkpoint/, policy.pt + policy.json), resumable, one training per
directory; each validation (micropush.learn.validation) pairs the policy against the nominal MPC
alone on fixed conditions and keeps it in snapshots/; with `train.final_eval`, the trained
policy's test-seed evaluation goes into its sidecar."""

from __future__ import annotations

import sys
from pathlib import Path

import pandas as pd
from omegaconf import DictConfig, OmegaConf

from micropush import loggers
from micropush.control.policy_file import update_sidecar
from micropush.learn import checkpoint, provenance
from micropush.learn.assemble import make_env, make_validation
from micropush.learn.env import DivergedError
from micropush.learn.fused_loss import native_bf16
from micropush.learn.sac import SACTrainer
from micropush.summary import summary_table


class TrainJobError(ValueError):
    """A training that cannot start; the message is one line."""


def train_job(cfg: DictConfig, out_dir: Path, choices: dict, accepted=None) -> None:
    """The training of `cfg` into train.dir; `accepted()` is called once it is accepted."""
    if choices.get("controller") != "resrl":
        raise TrainJobError(f"mode=train needs controller=resrl, not controller={choices.get('controller')}")
    if cfg.train.precision == "bf16" and native_bf16() is None:
        # emulated bfloat16 was measured at 3.0 env steps/s against float32's 36 on such a CPU
        raise TrainJobError("train.precision=bf16 is not allowed on this CPU: it has no native bfloat16 (no "
                            "avx512_bf16 or amx_bf16 flag), where bf16 runs about 10x slower than fp32; use train.precision=fp32")
    try:
        loggers.check(cfg)
    except loggers.TrackingError as e:
        raise TrainJobError(str(e)) from None
    out = Path(cfg.train.dir)
    if (out / "checkpoint").exists() and not cfg.train.resume:
        raise TrainJobError(f"train.dir={str(out)!r} already holds a checkpoint: pass train.resume=true to continue it, "
                            "or set another train.dir")
    try:
        with checkpoint.exclusive(out):
            if accepted is not None:
                accepted()
            try:
                logger = loggers.make_logger(cfg, out, out.name)
            except loggers.TrackingError as e:
                raise TrainJobError(str(e)) from None
            try:
                _train(cfg, out, out_dir, choices, logger)
            finally:
                loggers.close(logger)
    except (checkpoint.InUseError, checkpoint.FormatError) as e:
        raise TrainJobError(str(e)) from None
    except DivergedError as e:
        raise TrainJobError(str(e)) from None
    except KeyboardInterrupt:
        from micropush.jobs.eval import Interrupted

        state = checkpoint.load(out / "checkpoint")
        kept = f"its last checkpoint (step {state['step']})" if state else "no checkpoint yet"
        print(f"micropush: interrupted: the training in {str(out)!r} keeps {kept}; to go on, rerun with train.resume=true",
              file=sys.stderr)
        raise Interrupted(130) from None


def _train(cfg: DictConfig, out: Path, out_dir: Path, choices: dict, logger=None) -> None:
    from micropush.jobs.eval import evaluate

    env = make_env(cfg)
    config = OmegaConf.to_container(cfg, resolve=True)
    # a training reads no policy: the composed default (the shipped one) would read in its sidecar
    # as if this policy had been built from it
    config["controller"]["policy"] = None
    meta = {"config": config, "choices": choices, "commit": provenance.git_commit(), "command": provenance.command_line()}
    loggers.log_config(logger, cfg)
    final = SACTrainer(env, OmegaConf.to_object(cfg.train), out, meta, make_validation(cfg, env.weights),
                       on_row=lambda row: loggers.log_scalars(logger, row, row["step"], "train")).train()
    print(f"final evaluation: {final}")
    print(f"wrote {out / 'policy.pt'} and {out / 'eval.csv'}")
    if cfg.train.final_eval:
        # the trained policy on the test seeds, through the same path as mode=eval
        trained = OmegaConf.merge(cfg, {"controller": {"policy": str((out / "policy.pt").resolve())}})
        episodes = evaluate(trained, out_dir, choices)
        table = summary_table(episodes, ["controller", "curve", "flow"])
        print(table.to_string(float_format=lambda x: f"{x:.3f}"))
        loggers.log_scalars(logger, table.iloc[0].to_dict(), cfg.train.total_steps, "eval")
        # the test-seed result travels with the policy, beside the last training evaluation
        update_sidecar(out / "policy.pt", test_eval={
            "seeds": [int(s) for s in episodes.seed],
            **{k: (None if pd.isna(v) else float(v)) for k, v in table.iloc[0].items()}})
