"""The import graph's rules, read from the source (every import, a function's own included):
data flows one way, so no module imports one above it."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
PACKAGE = ROOT / "micropush"
# the command lines: they stand above everything, and nothing in the library imports them
ENTRY = {"micropush.run", "micropush.serve", "micropush.calibrate", "micropush.magscope", "micropush.track",
         "micropush.record", "micropush.replay", "micropush.view", "micropush.ship_policy", "micropush.recovery",
         "micropush.rig.__main__"}
# the core, bottom up: each may import only what is below it (or itself)
CORE = ("micropush.units", "micropush.seeding", "micropush.plant", "micropush.sensing", "micropush.sim", "micropush.task")
ABOVE_CORE = ("micropush.control", "micropush.learn", "micropush.rig", "micropush.jobs", "micropush.calibration",
              "micropush.build", "micropush.rollout")


def module_name(path: Path) -> str:
    parts = list(path.relative_to(ROOT).with_suffix("").parts)
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


MODULES = {module_name(p): p for p in PACKAGE.rglob("*.py")}


def imports(name: str) -> set[str]:
    """Every module `name` imports (top level and inside functions), as dotted names."""
    out = set()
    for node in ast.walk(ast.parse(MODULES[name].read_text())):
        if isinstance(node, ast.Import):
            out |= {a.name for a in node.names}
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            out.add(node.module)
            out |= {f"{node.module}.{a.name}" for a in node.names if f"{node.module}.{a.name}" in MODULES}
    return out


def within(name: str, package: str) -> bool:
    return name == package or name.startswith(package + ".")


def test_no_library_module_imports_a_command_line():
    bad = sorted((m, t) for m in MODULES if m not in ENTRY for t in imports(m) if t in ENTRY)
    assert not bad, bad


@pytest.mark.parametrize("layer", CORE)
def test_the_core_imports_nothing_above_it(layer):
    below = CORE[:CORE.index(layer) + 1]
    for m in (m for m in MODULES if within(m, layer)):
        for t in imports(m):
            if t.startswith("micropush"):
                assert any(within(t, b) for b in below), f"{m} imports {t}, above {layer}"
                assert not any(within(t, a) for a in ABOVE_CORE), f"{m} imports {t}"
            assert not t.split(".")[0] in ("hydra", "torch", "torchrl", "cvxpy"), f"{m} imports {t}"
