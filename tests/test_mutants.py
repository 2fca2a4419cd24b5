"""The mutation check's list (tests/mutants.py) stays applicable as the code moves: each mutant's
text occurs exactly once in its file, and the tests aimed at it exist."""

import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "tests"))
import mutants  # noqa: E402


@pytest.mark.parametrize("m", mutants.MUTANTS, ids=lambda m: m.name)
def test_every_mutant_finds_its_line_once_and_its_tests(m):
    assert (ROOT / m.path).read_text().count(m.old) == 1, m.path
    assert m.new != m.old
    for arg in m.tests:
        if arg.startswith("tests/"):
            assert (ROOT / arg.split("::")[0]).is_file(), arg
