"""The cell counts of the shipped study files (scripts/studies/*.toml), as docs/studies.md shows.

Each study is expanded as ``territory study`` would expand it (nothing runs): per study its
cells in all and, per sweep, its points (the product of its axes), measures and replicates.
``--markdown`` prints the table docs/studies.md includes (``scripts/check_docs.py --tables``
pastes it there).

    python scripts/study_cells.py [--markdown]
"""

from __future__ import annotations

import argparse
from collections import defaultdict
from pathlib import Path

from learning.cli.common import script_parser
from learning.experiments.study.spec import load_study

STUDIES = Path(__file__).resolve().parent / "studies"


def run(paths: list[Path] | None = None) -> list[dict]:
    """Per study: ``{"file", "cells", "sweeps": [(name, points, measures, replicates)]}``."""
    rows = []
    for path in paths or sorted(STUDIES.glob("*.toml")):
        spec = load_study(path)
        by_sweep: dict[str, list] = defaultdict(list)
        for cell in spec.cells:
            by_sweep[cell.sweep].append(cell)
        sweeps = []
        for name, cells in by_sweep.items():
            measures = sorted({c.measure for c in cells})
            replicates = len({c.replicate for c in cells})
            points = len(cells) // (len(measures) * replicates)
            sweeps.append((name, points, measures, replicates))
        rows.append({"file": path.name, "cells": len(spec.cells), "sweeps": sweeps})
    return rows


def markdown(rows: list[dict]) -> str:
    """The table of docs/studies.md: one row per study, its sweeps spelled out."""
    lines = [
        "| study file | cells | sweeps: points x measures x replicates |",
        "| --- | ---: | --- |",
    ]
    for row in rows:
        parts = [
            f"`{name}` {points} x {len(measures)} ({', '.join(measures)}) x {replicates}"
            for name, points, measures, replicates in row["sweeps"]
        ]
        lines.append(f"| `{row['file']}` | {row['cells']} | {'; '.join(parts)} |")
    return "\n".join(lines)


def build_parser() -> argparse.ArgumentParser:
    parser = script_parser(__doc__)
    parser.add_argument(
        "--markdown", action="store_true", help="print the Markdown table docs/studies.md holds"
    )
    return parser


def main(argv: list[str] | None = None) -> None:
    args = build_parser().parse_args(argv)
    rows = run()
    if args.markdown:
        print(markdown(rows))
        return
    for row in rows:
        print(f"{row['file']}: {row['cells']} cells")
        for name, points, measures, replicates in row["sweeps"]:
            print(f"  sweep {name}: {points} points x {len(measures)} measures x {replicates}")


if __name__ == "__main__":
    main()
