"""``territory reproduce --quick`` gives the numbers it gave before: the same seeds, the same rows.

The stored headline was made by the reproduction as it stood before the changes that made it
faster (lazy imports, the sessions' figures, numba's start) and again after them, with the same
result; any later change that moves a number of any stage shows here, row by row.
"""

from __future__ import annotations

import json
from dataclasses import asdict
from pathlib import Path

import pytest

from learning.experiments.paper.reproduce import (
    QUICK,
    REPORT_WIDTH,
    headline_topics,
    run_reproduce,
)

STORED = Path(__file__).with_name("reproduce_quick_headline.json")


@pytest.mark.slow
def test_the_quick_reproduction_prints_the_stored_headline(tmp_path):
    stored = json.loads(STORED.read_text())
    assert stored["budget"] == asdict(QUICK), "the quick budget changed: store a new headline"
    report = run_reproduce(tmp_path / "r", quick=True, seed=stored["seed"], log=lambda _: None)
    rows = report["headline"]
    assert [r["result"] for r in rows] == [r["result"] for r in stored["headline"]]
    differ = [(new, old) for new, old in zip(rows, stored["headline"], strict=True) if new != old]
    assert not differ, differ
    # report.md: the headline as one table a topic, each line of them at most 100 wide, each
    # topic's figures written.
    out = tmp_path / "r"
    top = (out / "report.md").read_text().split("## What the simulation reproduces")[0]
    assert top.count("\n### ") == len(headline_topics(report)) >= 4
    assert max(len(line) for line in top.splitlines() if line.startswith("|")) <= REPORT_WIDTH
    for topic in headline_topics(report):
        assert all((out / f).is_file() for f in topic.figures), topic.figures
