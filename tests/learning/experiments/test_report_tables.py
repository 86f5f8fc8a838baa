"""report.md's narrow tables: no line wider than asked, every word of every cell kept."""

from __future__ import annotations

import pytest

from learning.experiments.paper.reproduce import narrow_table

COLUMNS = ("result", "paper", "model", "robots")
ROWS = [
    {
        "result": "actor-critic guard (improved) vs NE invader, 10 trained tables: its test start",
        "paper": "(not in the paper)",
        "model": "4.27 +- 0.10 (n=10); test: vs ne 4.273 (optimal 3.976, optimal-r 4.452); "
        "arena: vs ne 3.77 (3.96, 4.12), vs ne-r 2.78 (2.91, 3.01)",
        "robots": "-",
    },
    {"result": "NE invader", "paper": "3.96", "model": "3.976", "robots": "-"},
]


def cells_of(table: str, columns: int) -> list[list[str]]:
    """The body's cells, column by column, in reading order."""
    body = table.splitlines()[2:]
    cols: list[list[str]] = [[] for _ in range(columns)]
    for line in body:
        parts = [p.strip() for p in line.strip("|").split(" | ")]
        assert len(parts) == columns, line
        for c, part in enumerate(parts):
            if part:
                cols[c].append(part)
    return cols


@pytest.mark.parametrize("width", [60, 100])
def test_a_narrow_table_fits_its_width_and_keeps_every_word(width):
    table = narrow_table(ROWS, COLUMNS, width)
    lines = table.splitlines()
    assert lines[0] == "| result | paper | model |"  # robots holds only "-": left out
    assert lines[1] == "| --- | --- | --- |"
    assert max(map(len, lines)) <= width
    cols = cells_of(table, 3)
    for c, name in enumerate(COLUMNS[:3]):
        assert " ".join(cols[c]).split() == " ".join(r[name] for r in ROWS).split()


def test_a_table_that_fits_is_one_line_a_row():
    table = narrow_table(ROWS[1:], COLUMNS[:3], 100)
    assert table.splitlines() == [
        "| result | paper | model |",
        "| --- | --- | --- |",
        "| NE invader | 3.96 | 3.976 |",
    ]
