"""The user documents: every result quoted in docs/results is the committed table cell it quotes
(docs/results/cells.json, tests/doc_cells.py), every link between the documents resolves, and the
README stays a guide."""

import re
from pathlib import Path

import pytest
from doc_cells import check, linked, linked_cells, load, propose, quotes

ROOT = Path(__file__).resolve().parent.parent
RESULTS = sorted((ROOT / "docs" / "results").glob("*.md"))


def test_there_are_results_documents():
    assert len(RESULTS) >= 6, RESULTS


@pytest.mark.parametrize("doc", RESULTS, ids=lambda p: p.name)
def test_every_number_quoted_in_a_results_document_is_the_cell_it_quotes(doc):
    """docs/results/cells.json ties each quote to one cell (table, row, column) of the tables the
    document links; the quote must be that cell's number at the precision it is quoted to."""
    tables = linked(doc)
    assert tables, f"{doc.name} links no committed table (../../tables/<name>.md) as its source"
    for table in tables:
        assert table.exists(), f"{doc.name} cites {table.name}, which is not committed"
    problems = check(doc, load().get(doc.name, []))
    assert not problems, f"{len(problems)} quote(s) of {doc.name}:\n" + "\n".join(problems[:20])


def test_cells_json_holds_only_documents_that_exist():
    assert set(load()) <= {d.name for d in RESULTS}


def test_the_check_fails_a_wrong_number_a_changed_cell_and_an_unrecorded_quote(tmp_path):
    tables, docs = tmp_path / "tables", tmp_path / "docs" / "results"
    tables.mkdir()
    docs.mkdir(parents=True)
    table = tables / "t.md"
    table.write_text("| method | flow | success | CTE (px) |\n|:--|--:|:--|:--|\n"
                     "| PID | 2 | 0.91 [0.85, 0.96] | 1.905 [1.80, 2.01] |\n"
                     "| MPC | 2 | 0.50 [0.40, 0.60] | 1.905 [1.70, 2.10] |\n\nLegend: 20 seeds, 0.837 px of noise.\n")
    doc = docs / "x.md"
    text = ("From [t](../../tables/t.md): at `flow.scale=2.25` the PID succeeds in 0.91 [0.85, 0.96], the MPC\n"
            "in 0.50, with a mean |CTE| of 1.91 px for the MPC.\n\nThe noise floor is 0.837 px.\n")
    doc.write_text(text)
    cells = linked_cells(doc, tables)
    entries = [propose(q, cells) for q in quotes(doc)]
    assert [(e["quote"], e["row"], e["column"], e["part"]) for e in entries] == [
        ("0.91 [0.85, 0.96]", 1, "success", 0), ("0.50", 2, "success", 0), ("1.91", 2, "CTE (px)", 0),
        ("0.837", 0, "legend", 1)]  # config values in code are no quote; 1.91 is the MPC's: the words say so
    assert check(doc, entries, tables) == []
    doc.write_text(text.replace("in 0.50", "in 0.60"))  # a wrong number, though another cell holds 0.60
    assert check(doc, entries, tables) == [
        "docs/results/x.md:2 quotes 0.60, but its cell (t.md, row 2 'MPC | 2', column 'success') holds 0.50 0.40 0.60"]
    doc.write_text(text)
    table.write_text(table.read_text().replace("0.91 [0.85, 0.96]", "0.88 [0.80, 0.94]"))  # the table rerun
    assert "quotes 0.91 [0.85, 0.96], but its cell (t.md, row 1 'PID | 2', column 'success') holds 0.88 0.80 0.94" \
        in check(doc, entries, tables)[0]
    doc.write_text(text + "\nA new claim: 0.95.\n")
    assert any("quotes 0.95 and cells.json ties it to no cell" in p for p in check(doc, entries, tables))
    doc.write_text(text.split("\n\n")[0] + "\n")
    assert any("which the document no longer quotes" in p for p in check(doc, entries, tables))


@pytest.mark.parametrize("doc", [ROOT / "README.md", *sorted((ROOT / "docs").rglob("*.md"))],
                         ids=lambda p: str(p.relative_to(ROOT)))
def test_every_relative_link_resolves(doc):
    for target in re.findall(r"\]\(([^)#:\s]+)(?:#[^)]*)?\)", doc.read_text()):
        assert (doc.parent / target).exists(), f"{doc.relative_to(ROOT)} links {target}, which does not exist"


def test_the_readme_is_a_guide():
    lines = (ROOT / "README.md").read_text().splitlines()
    assert len(lines) <= 350, len(lines)
