"""A property of the whole config surface (Hypothesis): any overrides of any group's keys, NaN, inf,
huge, negative and wrongly typed values included, either give a run whose rows are finite and
truthful, or a one-line refusal that names the key. The default run tries a short budget in
process (the CLI's own path: compose, validate, build, roll out); `make test-slow` a long one, and
a few examples through the real command line, where a refusal must also write nothing."""

from __future__ import annotations

import math
import os
import subprocess
import sys
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from omegaconf import OmegaConf

from micropush.build import Builder
from micropush.config import compose_config, one_line
from micropush.rollout import run_episode
from micropush.schema import ConfigError, validate

ROOT = Path(__file__).resolve().parent.parent
CONTROLLERS = ("pid", "mpc", "mpc_measured")
GROUPS = ("simulator", "flow", "curve", "task", "controller", "eval")
OUTCOMES = {"success", "failure", "truncated", "invalid"}


def leaf_keys(controller: str) -> list[str]:
    cfg = compose_config([f"controller={controller}"])
    cfg = {g: OmegaConf.to_container(cfg[g], resolve=True) for g in GROUPS}
    keys = []

    def walk(node, prefix):
        for k, v in node.items():
            if k.startswith("_"):
                continue
            if isinstance(v, dict):
                walk(v, f"{prefix}{k}.")
            else:
                keys.append(f"{prefix}{k}")
    walk({g: cfg[g] for g in GROUPS}, "")
    return keys


KEYS = {c: leaf_keys(c) for c in CONTROLLERS}
VALUES = st.one_of(
    st.sampled_from(["nan", "inf", "-inf", "1e308", "-1e308", "-1", "0", "1e9", "1e-300", "abc", "[]", "[1,2]",
                     "true", "null", "''"]),
    st.integers(min_value=-10**12, max_value=10**12).map(str),
    st.floats(allow_nan=True, allow_infinity=True).map(repr),
)


@st.composite
def overrides(draw):
    controller = draw(st.sampled_from(CONTROLLERS))
    keys = draw(st.lists(st.sampled_from(KEYS[controller]), min_size=1, max_size=3, unique=True))
    return [f"controller={controller}", "task.max_steps=60", "eval.episodes=1", "train.dir=runs/train/property"] + \
        [f"{k}={draw(VALUES)}" for k in keys]


def attempt(args: list[str]) -> dict | str:
    """The entry point's path in process: the row of one short episode, or the one-line refusal."""
    try:
        cfg = compose_config(args)
        validate(cfg)
        task, controller = Builder(cfg)()
    except ConfigError as e:
        return str(e)
    except (ValueError, FileNotFoundError) as e:  # the constructors' one-line errors
        return str(e).strip('"')
    except Exception as e:  # noqa: BLE001 - Hydra's composition and parse errors, as the CLI words them
        if type(e).__module__.startswith(("hydra", "omegaconf")):
            return one_line(e)
        raise
    row, _ = run_episode(task, controller, seed=int(cfg.eval.seed), trace=False)
    return row


def check(args: list[str]) -> None:
    got = attempt(args)
    if isinstance(got, str):
        assert "\n" not in got and got.strip(), (args, got)
        named = [a.split("=")[0] for a in args[4:]]
        assert any(k in got or k.split(".")[-1] in got for k in named) or "controller" in got, (args, got)
        return
    assert got["outcome"] in OUTCOMES, (args, got)
    assert got["success"] == int(got["outcome"] == "success"), (args, got)
    if got["outcome"] != "invalid":
        for key in ("cte_mean", "cte_max", "progress", "command_variation", "contact_fraction", "time_s"):
            assert math.isfinite(got[key]), (args, key, got)
    if got["success"]:
        assert got["progress"] == 1.0 and got["steps"] >= 1, (args, got)


@settings(max_examples=25, deadline=None, derandomize=True, suppress_health_check=[HealthCheck.too_slow])
@given(overrides())
def test_any_overrides_give_truthful_rows_or_one_line(args):
    check(args)


@pytest.mark.slow
@settings(max_examples=400, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(overrides())
def test_any_overrides_give_truthful_rows_or_one_line_long(args):
    check(args)


@pytest.mark.slow
@settings(max_examples=20, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(overrides())
def test_through_the_cli_a_refusal_is_exit_2_one_line_and_writes_nothing(tmp_path_factory, args):
    cwd = tmp_path_factory.mktemp("cli")
    p = subprocess.run([sys.executable, "-m", "micropush.run", *args, "eval.progress=false"], cwd=cwd,
                       capture_output=True, text=True, timeout=300, env={**os.environ, "PYTHONPATH": str(ROOT)})
    if p.returncode == 0:
        return
    lines = [line for line in p.stderr.splitlines() if line.strip()]
    assert p.returncode == 2 and len(lines) == 1 and lines[0].startswith("micropush: error: "), (args, p.stderr[-2000:])
    assert not any(cwd.iterdir()), (args, list(cwd.rglob("*")))
