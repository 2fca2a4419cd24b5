"""The training job of `python -m micropush.run mode=train controller=resrl`: SAC for the residual
into `train.dir` (eval.csv, checkpoint/, policy.pt + policy.json), resumable, one training per
directory; eval_reference.csv holds the nominal MPC alone on the same evaluation seeds and plant
randomisation (written once: the level the evaluation rows are read against); with
`train.final_eval`, the trained policy's test-seed evaluation goes into its sidecar."""

from __future__ import annotations

from pathlib import Path

import pandas as pd
from omegaconf import DictConfig, OmegaConf

from micropush.build import build_nominal_mpc, build_task
from micropush.control.policy_file import update_sidecar
from micropush.learn import checkpoint, provenance
from micropush.learn.env import ResidualPushEnv
from micropush.learn.fused_loss import native_bf16
from micropush.learn.sac import SACTrainer, evaluate_policy
from micropush.results import summary_table, write_atomic


class TrainJobError(ValueError):
    """A training that cannot start; the message is one line."""


def train_job(cfg: DictConfig, out_dir: Path, choices: dict) -> None:
    if choices.get("controller") != "resrl":
        raise TrainJobError(f"mode=train needs controller=resrl, not controller={choices.get('controller')}")
    if cfg.train.precision == "bf16" and native_bf16() is None:
        # emulated bfloat16 was measured at 3.0 env steps/s against float32's 36 on such a CPU
        raise TrainJobError("train.precision=bf16 is not allowed on this CPU: it has no native bfloat16 (no "
                            "avx512_bf16 or amx_bf16 flag), where bf16 runs about 10x slower than fp32; use train.precision=fp32")
    out = Path(cfg.train.dir)
    if (out / "checkpoint").exists() and not cfg.train.resume:
        raise TrainJobError(f"train.dir={str(out)!r} already holds a checkpoint: pass train.resume=true to continue it, "
                            "or set another train.dir")
    try:
        with checkpoint.exclusive(out):
            _train(cfg, out, out_dir, choices)
    except checkpoint.InUseError as e:
        raise TrainJobError(str(e)) from None


REFERENCE = "eval_reference.csv"


def make_env(cfg: DictConfig, randomize: bool) -> ResidualPushEnv:
    """The training (`randomize=True`: randomised resets) or the evaluation environment. Both draw
    the plant from `train.randomize`: the validation episodes (seeds train.eval_seed...) run under
    the same plant randomisation as training; the test seeds 0-19 (train.final_eval, mode=eval)
    never do."""
    ranges = OmegaConf.to_container(cfg.train.randomize, resolve=True)
    ctl = cfg.controller
    return ResidualPushEnv(build_task(cfg, randomize=randomize, plant_ranges=ranges), build_nominal_mpc(cfg), ctl.alpha,
                           gate=ctl.gate, observe_flow=ctl.observe_flow)


def write_reference(cfg: DictConfig, out: Path) -> Path:
    """The nominal MPC alone on the training's evaluation seeds and plant randomisation, as one row
    in out/eval_reference.csv; on its own copy of the evaluation task, so that the training's
    evaluations are untouched."""
    seeds = list(range(cfg.train.eval_seed, cfg.train.eval_seed + cfg.train.eval_episodes))
    row = {"reference": "mpc", "seeds": f"{seeds[0]}-{seeds[-1]}", **evaluate_policy(make_env(cfg, randomize=False), None, seeds)}
    return write_atomic(pd.DataFrame([row]), out / REFERENCE)


def _train(cfg: DictConfig, out: Path, out_dir: Path, choices: dict) -> None:
    from micropush.jobs import evaluate

    env, eval_env = make_env(cfg, randomize=True), make_env(cfg, randomize=False)
    if not (out / REFERENCE).exists():
        write_reference(cfg, out)
    config = OmegaConf.to_container(cfg, resolve=True)
    # a training reads no policy: the composed default (the shipped one) would read in its sidecar
    # as if this policy had been built from it
    config["controller"]["policy"] = None
    meta = {"config": config, "choices": choices, "commit": provenance.git_commit(), "command": provenance.command_line()}
    final = SACTrainer(env, eval_env, OmegaConf.to_object(cfg.train), out, meta).train()
    print(f"final evaluation: {final}")
    print(f"wrote {out / 'policy.pt'} and {out / 'eval.csv'}")
    if cfg.train.final_eval:
        # the trained policy on the test seeds, through the same path as mode=eval
        cfg.controller.policy = str((out / "policy.pt").resolve())
        episodes = evaluate(cfg, out_dir, choices)
        table = summary_table(episodes, ["controller", "curve", "flow"])
        print(table.to_string(float_format=lambda x: f"{x:.3f}"))
        # the test-seed result travels with the policy, beside the last training evaluation
        update_sidecar(out / "policy.pt", test_eval={
            "seeds": [int(s) for s in episodes.seed],
            **{k: (None if pd.isna(v) else float(v)) for k, v in table.iloc[0].items()}})
