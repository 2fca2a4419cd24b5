"""The user documents: every result quoted in docs/results comes from a committed table, every
link between the documents resolves, and the README stays a guide."""

import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
RESULTS = sorted((ROOT / "docs" / "results").glob("*.md"))
TABLE_LINK = re.compile(r"\]\((?:\.\./)+tables/([\w-]+\.md)\)")
NUMBER = re.compile(r"(?<![\w.])[+-]?\d+\.\d+(?![\w.])")


def quoted_numbers(text: str) -> list[str]:
    """The numbers with two or more decimals that a document quotes, outside code and link targets
    (config values such as `flow.scale=1.5` and file names are not results)."""
    text = re.sub(r"`[^`]*`", " ", text)
    text = re.sub(r"alpha = [\d.]+", " ", text)  # the bound a policy was trained with is its name
    text = re.sub(r"\]\([^)]*\)", "]", text)
    return [n for n in NUMBER.findall(text) if len(n.split(".")[1]) >= 2]


def table_values(paths: list[Path]) -> list[float]:
    values = []
    for path in paths:
        values += [float(n) for n in re.findall(r"[+-]?\d+(?:\.\d+)?", path.read_text())]
    return values


def found(number: str, values: list[float]) -> bool:
    """`number` is a table value at the precision it is quoted to (0.91 quotes 0.905 to 0.915)."""
    x, decimals = float(number), len(number.split(".")[1])
    return any(abs(x - v) <= 0.5 * 10 ** -decimals + 1e-9 for v in values)


def test_there_are_results_documents():
    assert len(RESULTS) >= 6, RESULTS


@pytest.mark.parametrize("doc", RESULTS, ids=lambda p: p.name)
def test_every_number_quoted_in_a_results_document_is_in_its_tables(doc):
    text = doc.read_text()
    tables = [ROOT / "tables" / name for name in dict.fromkeys(TABLE_LINK.findall(text))]
    assert tables, f"{doc.name} links no committed table (../../tables/<name>.md) as its source"
    for table in tables:
        assert table.exists(), f"{doc.name} cites {table.name}, which is not committed"
    values = table_values(tables)
    missing = [n for n in quoted_numbers(text) if not found(n, values)]
    assert not missing, f"{doc.name} quotes numbers that none of {[t.name for t in tables]} holds: {missing}"


def test_the_check_catches_a_number_that_no_table_holds(tmp_path):
    table = tmp_path / "t.md"
    table.write_text("| a | b |\n|---|---|\n| 0.905 | +0.25 [+0.12, +0.39] |\n")
    values = table_values([table])
    assert found("0.91", values) and found("0.90", values) and found("+0.25", values) and found("0.12", values)
    assert not found("0.92", values) and not found("0.250", values[:0])
    assert quoted_numbers("at `flow.scale=1.55` see [x](../../tables/t.md): 0.91 and 12.50 px, 1.5x") == ["0.91", "12.50"]


@pytest.mark.parametrize("doc", [ROOT / "README.md", *sorted((ROOT / "docs").rglob("*.md"))],
                         ids=lambda p: str(p.relative_to(ROOT)))
def test_every_relative_link_resolves(doc):
    for target in re.findall(r"\]\(([^)#:\s]+)(?:#[^)]*)?\)", doc.read_text()):
        assert (doc.parent / target).exists(), f"{doc.relative_to(ROOT)} links {target}, which does not exist"


def test_the_readme_is_a_guide():
    lines = (ROOT / "README.md").read_text().splitlines()
    assert len(lines) <= 350, len(lines)
