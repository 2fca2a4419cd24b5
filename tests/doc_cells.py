"""Which table cell each number of docs/results quotes (docs/results/cells.json), and the check.

    python tests/doc_cells.py            what cells.json lacks or holds stale, with proposals
    python tests/doc_cells.py --write    cells.json with those proposals (review them)

A quote is a number with two or more decimals in a results document, outside code and link
targets, or such a number with its interval, `0.91 [0.85, 0.96]`. Each is keyed by its paragraph
(the paragraph's text with every number masked, hashed) and its place there, so that a quote whose
number is edited keeps its key, and its recorded cell then says the number is wrong; cells.json
ties it to one cell of a committed table: the table, the row (its number and its key cells), the
column and which of the cell's numbers (an interval's estimate is 0, its ends 1 and 2). A table's
legend (its text below the rows) is row 0, column "legend".

The proposal for a quote no entry holds is the cell that holds its number(s) at the precision it
is quoted to, and where several do, the one whose row and column words the words just before the
quote (three times) and its sentence (then its paragraph) share most; where that still ties, the first, marked `"tie": n`. An entry,
once written, is never re-proposed: a quote whose number no longer matches its cell fails until
the number is right (or its entry is removed on purpose).
"""

from __future__ import annotations

import hashlib
import json
import re
import sys
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
DOCS = ROOT / "docs" / "results"
CELLS = DOCS / "cells.json"
TABLES = ROOT / "tables"
TABLE_LINK = re.compile(r"\]\((?:\.\./)+tables/([\w-]+\.md)\)")
NUMBER = r"[+-]?\d+(?:\.\d+)?"
# a number with decimals, and the interval that may follow it
QUOTE = re.compile(r"(?<![\w.])([+-]?\d+\.\d+)(?:\s*\[([+-]?\d+\.\d+),\s*([+-]?\d+\.\d+)\])?(?!\w|\.\d)")
NEAR = 60  # characters before a quote that name what it quotes, most often
WORD = re.compile(r"[a-z][a-z0-9_=.+]*|\d+(?:\.\d+)?")


def words(text: str) -> set[str]:
    """The words of `text`, a number in one spelling (1.0 and 1 are one word)."""
    out = set()
    for w in WORD.findall(text.lower()):
        w = w.strip(".,;:()[]")
        out.add(f"{float(w):g}" if re.fullmatch(r"\d+(?:\.\d+)?", w) else w)
    return out


@dataclass
class Cell:
    table: str
    row: int        # 1 = the first row under the header; 0 = the legend
    label: str      # the row's key cells (those before its first result), as the table prints them
    column: str
    numbers: list[str]
    context: set[str]  # the words of its row's key cells and of its column
    key: bool = False  # a key cell of its row (a quote quotes a result, not a row's key, first)


def parse_table(path: Path) -> list[Cell]:
    lines = path.read_text().splitlines()
    rows = [line for line in lines if line.startswith("|")]
    header = [c.strip() for c in rows[0].strip("|").split("|")]
    cells = []
    for i, line in enumerate(rows[2:], 1):
        values = [c.strip() for c in line.strip("|").split("|")]
        # the cells before the row's first interval (a row of no interval: its first cell)
        first = next((j for j, v in enumerate(values) if "[" in v), 1)
        label = " | ".join(values[:max(first, 1)])
        for j, (column, v) in enumerate(zip(header, values)):
            cells.append(Cell(path.name, i, label, column, re.findall(NUMBER, v), words(label) | words(column),
                              key=j < first))
    legend = " ".join(line for line in lines if line.strip() and not line.startswith("|"))
    cells.append(Cell(path.name, 0, "legend", "legend", re.findall(NUMBER, legend), set()))
    return cells


def masked(text: str) -> str:
    """What is not a quote: code, link targets and a policy's alpha (its name) blanked, keeping offsets."""
    blank = lambda m: re.sub(r"[^\n]", " ", m.group())  # noqa: E731  (lines kept: quotes keep their line)
    text = re.sub(r"`[^`]*`", blank, text)
    text = re.sub(r"alpha = [\d.]+|\ba=[\d.]+", blank, text)  # a policy's bound is its name, not a result
    return re.sub(r"\]\([^)]*\)", lambda m: "]" + " " * (len(m.group()) - 1), text)


@dataclass
class Quote:
    doc: str
    line: int
    numbers: list[str]
    key: str        # "<paragraph hash>:<place in it>"
    near: set[str]       # the words just before it (its clause: "clover at 2x")
    sentence: set[str]
    paragraph: set[str]

    @property
    def text(self) -> str:
        return self.numbers[0] + (f" [{self.numbers[1]}, {self.numbers[2]}]" if len(self.numbers) == 3 else "")


def quotes(doc: Path) -> list[Quote]:
    text = masked(doc.read_text())
    out = []
    offset = 0
    for paragraph in re.split(r"(\n\s*\n)", text):
        start, offset = offset, offset + len(paragraph)
        found = [m for m in QUOTE.finditer(paragraph) if len(m.group(1).split(".")[1]) >= 2]
        if not found:
            continue
        digest = hashlib.sha1(re.sub(NUMBER, "#", paragraph).encode()).hexdigest()[:10]
        table_row = paragraph.lstrip().startswith("|")
        for place, m in enumerate(found):
            if table_row:  # a table in the document: its row and its column's header
                line_start = paragraph.rfind("\n", 0, m.start()) + 1
                line_end = paragraph.find("\n", m.end())
                row = paragraph[line_start:line_end if line_end >= 0 else None]
                header = paragraph.lstrip().split("\n", 1)[0].strip("|").split("|")
                col = row[:m.start() - line_start].count("|") - 1
                sentence = words(row) | words(header[col] if 0 <= col < len(header) else "")
            else:
                a = max(paragraph.rfind(". ", 0, m.start()), paragraph.rfind(".\n", 0, m.start()), 0)
                ends = [x for x in (paragraph.find(". ", m.end()), paragraph.find(".\n", m.end())) if x >= 0]
                sentence = words(paragraph[a:min(ends) if ends else len(paragraph)])
            numbers = [g for g in m.groups() if g]
            near = sentence if table_row else words(paragraph[max(0, m.start() - NEAR):m.start()])
            out.append(Quote(doc.name, text.count("\n", 0, start + m.start()) + 1, numbers, f"{digest}:{place}",
                             near - set(numbers), sentence - set(numbers), words(paragraph) - set(numbers)))
    return out


def matches(quoted: str, value: str) -> bool:
    """`quoted` is `value` at the precision it is quoted to (0.91 quotes 0.905 to 0.915)."""
    decimals = len(quoted.split(".")[1]) if "." in quoted else 0
    return abs(float(quoted) - float(value)) <= 0.5 * 10 ** -decimals + 1e-9


def holds(cell: Cell, part: int, numbers: list[str]) -> bool:
    got = cell.numbers[part:part + len(numbers)]
    return len(got) == len(numbers) and all(matches(q, v) for q, v in zip(numbers, got))


def candidates(quote: Quote, cells: list[Cell]) -> list[tuple[Cell, int]]:
    if len(quote.numbers) == 3:  # an interval: a whole cell of the tables
        return [(c, 0) for c in cells if c.row and len(c.numbers) == 3 and holds(c, 0, quote.numbers)]
    return [(c, k) for c in cells for k in range(len(c.numbers)) if holds(c, k, quote.numbers)]


def method(cell: Cell) -> tuple[str, str]:
    return cell.table, cell.label.split(" | ")[0]


def propose(quote: Quote, cells: list[Cell], anchors: list[Cell] = ()) -> dict | None:
    """The cell `quote` most likely quotes; `anchors`: the cells of the quotes of its paragraph that
    only one cell holds (a paragraph is most often about one or two methods, rows)."""
    found = candidates(quote, cells)
    if not found:
        return None
    methods = [method(a) for a in anchors]
    rows = [(a.table, a.row) for a in anchors]
    for near, context in ((quote.near, quote.sentence), (quote.near, quote.paragraph)):
        scores = [3 * len(c.context & near) + len(c.context & context) - c.key + 2 * methods.count(method(c))
                  + rows.count((c.table, c.row)) for c, _ in found]
        best = max(scores)
        found = [f for f, s in zip(found, scores) if s == best]
        if len(found) == 1:
            break
    cell, part = found[0]
    entry = {"key": quote.key, "quote": quote.text, "table": cell.table, "row": cell.row, "label": cell.label,
             "column": cell.column, "part": part}
    if len(found) > 1:  # chosen among cells of the same number(s), not by the words
        entry["tie"] = len(found)
    held = len(candidates(quote, cells))
    if held > 1:
        entry["among"] = held  # how many cells of the linked tables hold this number
    return entry


def linked(doc: Path, tables: Path = TABLES) -> list[Path]:
    """The committed tables `doc` links (../../tables/<name>.md), in the order it first links them."""
    return [tables / name for name in dict.fromkeys(TABLE_LINK.findall(doc.read_text()))]


def linked_cells(doc: Path, tables: Path = TABLES) -> list[Cell]:
    return [c for path in linked(doc, tables) for c in parse_table(path)]


def check(doc: Path, entries: list[dict], tables: Path = TABLES) -> list[str]:
    """What is wrong with `doc`'s quotes against their recorded cells (empty: nothing)."""
    by_key = {e["key"]: e for e in entries}
    cells = {(c.table, c.row, c.column): c for c in linked_cells(doc, tables)}
    problems = []
    seen = set()
    for q in quotes(doc):
        seen.add(q.key)
        e = by_key.get(q.key)
        where = f"docs/results/{doc.name}:{q.line}"
        if e is None:
            problems.append(f"{where} quotes {q.text} and cells.json ties it to no cell (python tests/doc_cells.py)")
            continue
        cell = cells.get((e["table"], e["row"], e["column"]))
        if cell is None:
            problems.append(f"{where} quotes {q.text} from {e['table']} row {e['row']} column {e['column']!r}, "
                            "which the tables it links do not have")
        elif cell.label != e["label"]:
            problems.append(f"{where} quotes {q.text} from {e['table']} row {e['row']}, which is now {cell.label!r}, "
                            f"not {e['label']!r}")
        elif not holds(cell, e["part"], q.numbers):
            problems.append(f"{where} quotes {q.text}, but its cell ({e['table']}, row {e['row']} {e['label']!r}, "
                            f"column {e['column']!r}) holds {' '.join(cell.numbers) or 'no number'}")
    problems += [f"cells.json holds {e['key']} of {doc.name} ({e['quote']}), which the document no longer quotes"
                 for e in entries if e["key"] not in seen]
    return problems


def load() -> dict[str, list[dict]]:
    return json.loads(CELLS.read_text()) if CELLS.exists() else {}


def main(argv: list[str]) -> int:
    recorded, out, lines = load(), {}, []
    for doc in sorted(DOCS.glob("*.md")):
        kept = {e["key"]: e for e in recorded.get(doc.name, [])}
        cells, entries, keys = linked_cells(doc), [], set()
        anchors: dict[str, list[Cell]] = {}
        for q in quotes(doc):
            if len(found := candidates(q, cells)) == 1:
                anchors.setdefault(q.key.split(":")[0], []).append(found[0][0])
        for q in quotes(doc):
            keys.add(q.key)
            if q.key in kept:
                entries.append(kept[q.key])
                continue
            entry = propose(q, cells, anchors.get(q.key.split(":")[0], []))
            if entry is None:
                lines.append(f"docs/results/{doc.name}:{q.line}: {q.text} is in no cell of its linked tables")
                continue
            tie = f" (tie of {entry['tie']})" if "tie" in entry else ""
            lines.append(f"docs/results/{doc.name}:{q.line}: {q.text} -> {entry['table']} row {entry['row']} "
                         f"{entry['label']!r}, {entry['column']!r}{tie}")
            entries.append(entry)
        lines += [f"docs/results/{doc.name}: drops {k} ({e['quote']}), no longer quoted" for k, e in kept.items()
                  if k not in keys]
        out[doc.name] = entries
    print("\n".join(lines) or "cells.json ties every quote to its cell")
    if "--write" in argv:
        # one quote a line: a document's edit is a diff of its quotes' lines
        body = ",\n".join(f" {json.dumps(doc)}: [\n" + ",\n".join(f"  {json.dumps(e)}" for e in entries) + "\n ]"
                           for doc, entries in out.items())
        CELLS.write_text("{\n" + body + "\n}\n")
        print(f"wrote {CELLS} ({sum(map(len, out.values()))} quotes)")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
