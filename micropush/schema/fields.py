"""The schema fields: a required or optional value with its allowed range, and its one-line error."""

from __future__ import annotations

import math
from dataclasses import field
from typing import Any

from omegaconf import MISSING, DictConfig, ListConfig


class ConfigError(ValueError):
    """A config value that is not allowed; the message is one line."""


def _v(*, gt=None, ge=None, lt=None, le=None, choices=None, unit: str = "") -> Any:
    """A required schema field with an allowed range (strict gt/lt, inclusive ge/le) or choices."""
    meta = {"gt": gt, "ge": ge, "lt": lt, "le": le, "choices": choices, "unit": unit}
    return field(default=MISSING, metadata=meta)


def _opt(*, gt=None, ge=None, lt=None, le=None, unit: str = "") -> Any:
    """An optional schema field (default null) with an allowed range when set."""
    meta = {"gt": gt, "ge": ge, "lt": lt, "le": le, "choices": None, "unit": unit}
    return field(default=None, metadata=meta)


def _allowed(meta: dict) -> str:
    if meta.get("choices") is not None:
        return "one of " + ", ".join(map(str, meta["choices"]))
    parts = [f"{op} {meta[k]}" for k, op in (("gt", ">"), ("ge", ">="), ("lt", "<"), ("le", "<=")) if meta.get(k) is not None]
    text = " and ".join(parts) if parts else "a finite number"
    return text + (f" ({meta['unit']})" if meta.get("unit") else "")


def _check_value(key: str, value: Any, meta: dict) -> None:
    if value is None:
        return
    values = list(value) if isinstance(value, (list, tuple, ListConfig)) else [value]
    for v in values:
        if meta.get("choices") is not None:
            if v not in meta["choices"]:
                raise ConfigError(f"{key}={value!r} is not allowed: must be {_allowed(meta)}")
            continue
        if isinstance(v, bool) or not isinstance(v, (int, float)):
            continue
        bad = not math.isfinite(v)
        bad |= meta.get("gt") is not None and not v > meta["gt"]
        bad |= meta.get("ge") is not None and not v >= meta["ge"]
        bad |= meta.get("lt") is not None and not v < meta["lt"]
        bad |= meta.get("le") is not None and not v <= meta["le"]
        if bad:
            raise ConfigError(f"{key}={value!r} is not allowed: must be {_allowed(meta)}")


def _order(node: DictConfig, key: str, low: str, high: str) -> None:
    if not node[low] <= node[high]:
        raise ConfigError(
            f"{key}.{low}={node[low]!r} is not allowed: must be <= {key}.{high}={node[high]!r}"
        )
