"""python -m micropush.serve and python -m micropush.rig: the served controller and the rig emulator."""

from __future__ import annotations

import re
from dataclasses import dataclass
from typing import Optional

from omegaconf import MISSING, DictConfig

from micropush.schema.fields import ConfigError, _opt, _v

LOOPBACK = ("127.0.0.1", "localhost", "[::1]")
ADDRESS = re.compile(r"^tcp://(?P<host>\[[0-9a-fA-F:]+\]|[^:/\[\]]+):(?P<port>\d{1,5}|\*)$")


def check_address(key: str, address: str) -> str:
    """A ZeroMQ endpoint tcp://HOST:PORT or ipc://PATH; returns its host ("" for ipc)."""
    if str(address).startswith("ipc://") and len(str(address)) > len("ipc://"):
        return ""
    m = ADDRESS.match(str(address))
    if m is None or (m["port"] != "*" and not 0 < int(m["port"]) < 65536):
        raise ConfigError(f"{key}={address!r} is not allowed: must be tcp://HOST:PORT (port 1-65535) or ipc://PATH")
    return m["host"]


@dataclass
class ServeSchema:
    bind: str = MISSING
    keys: Optional[str] = None     # a directory of CurveZMQ keys (python -m micropush.serve keys DIR)
    budget_ms: Optional[float] = _opt(gt=0, le=10_000, unit="ms")
    max_bytes: int = _v(ge=256, le=16_777_216, unit="bytes")
    max_skip: int = _v(ge=1, le=10_000, unit="frames")       # frames one step message may advance
    claim_after_s: float = _v(gt=0, le=86_400, unit="s")     # an idle episode another client may replace
    record: Optional[str] = None   # the served episodes' recordings (null: runs/serve/<time>-<pid>)

    @staticmethod
    def cross_check(node: DictConfig, key: str) -> None:
        host = check_address(f"{key}.bind", node.bind)
        if host and host not in LOOPBACK and node["keys"] is None:
            raise ConfigError(f"{key}.bind={node.bind!r} is not allowed without keys: beyond 127.0.0.1 a server "
                              f"authenticates its clients (CurveZMQ: {key}.keys=DIR, made by python -m "
                              "micropush.serve keys DIR)")


@dataclass
class RigSchema:
    server: str = MISSING
    lockstep: bool = False
    keys: Optional[str] = None          # the server's public and this client's keys (CurveZMQ)
    deadline_ms: Optional[float] = _opt(gt=0, le=10_000, unit="ms")
    zero_after: int = _v(ge=1, le=1_000_000, unit="frames")
    timeout_s: float = _v(gt=0, le=3600, unit="s")
    out: Optional[str] = None           # the emulator's run directory (null: runs/rig/<time>-<pid>)
    resume: bool = False                # finish the interrupted run in `out`, as eval.resume does

    @staticmethod
    def cross_check(node: DictConfig, key: str) -> None:
        check_address(f"{key}.server", node.server)
        if node.resume and node.out is None:
            raise ConfigError(f"{key}.resume=true is not allowed without {key}.out: name the interrupted run's "
                              "directory (its finished episodes are kept, the rest run)")
