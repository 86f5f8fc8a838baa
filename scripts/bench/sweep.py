"""Scaling of the study runner: the same study on 1 and on 2 process-pool workers.

The study (``--backend physics``, the default): ``--cells`` frozen-table evaluations on the
physics robots (floor friction from 1.0 down to 0.3), ``--games`` games each, vs the optimal
guard; the table is trained once beforehand, so the timings are the cells plus the pool's
start-up. ``--backend kinematic``: online sessions of ``--games`` games on the kinematic model
(start jitter from 0 to 7 cm). Wall times include everything ``territory study`` does (checks,
pool, storing cells, tables, figures); the runs must give identical result tables (checked).

    python scripts/bench/sweep.py [--backend physics] [--cells 8] [--games 24] [--repeats 3]

24 physics games a cell is about 4 s of work, the size of a frozen cell of the shipped studies
(20 games); each worker's fixed start-up (interpreter, imports, PyBullet, numba's cache: about
2 s) weighs more on smaller cells. ``cell work`` is the sum of the cells' own wall times: how
much slower each cell runs when two run at once, which is the machine's (two vCPUs), not the
pool's.
"""

from __future__ import annotations

import argparse
import json
import os
import tempfile
import time
from pathlib import Path

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numpy as np

from learning.cli.common import positive_int, script_parser
from learning.experiments.study.run import run_study
from learning.experiments.study.spec import parse_study
from learning.presets import preset
from learning.qtable import QTable, save_qtable
from learning.train.run import run_training


def study(qtable: Path, cells: int, games: int, time_limit: float, backend: str) -> dict:
    base = {"backend": backend, "guard": "optimal", "time_limit": time_limit}
    if backend == "kinematic":
        jitter = [round(float(v), 4) for v in np.linspace(0.0, 0.07, cells)]
        return {
            "name": "bench",
            "base": base,
            "measure": {"online": {"games": games}},
            "axes": {"start_position_jitter": jitter},
        }
    frictions = [round(float(v), 4) for v in np.linspace(1.0, 0.3, cells)]
    return {
        "name": "bench",
        "qtable": str(qtable),
        "base": base,
        "measure": {"frozen": {"games": games}},
        "axes": {"floor_friction": frictions},
    }


def run(
    cells: int = 8,
    games: int = 24,
    workers=(1, 2),
    time_limit: float = 120.0,
    repeats: int = 1,
    backend: str = "physics",
) -> dict:
    """Time the study on each worker count, ``repeats`` times interleaved; medians count.

    Interleaving (1, 2, 1, 2, ...) spreads the shared machine's slow spells over both counts.
    """
    with tempfile.TemporaryDirectory(prefix="bench-sweep-") as tmp:
        root = Path(tmp)
        if backend == "physics":  # the frozen cells' table (the online cells start at zero)
            trained = run_training(preset("paper", guard="optimal", runs=1, epochs=400), workers=1)
            save_qtable(root / "table.npz", QTable(trained.simulations[0].q))
        spec = parse_study(study(root / "table.npz", cells, games, time_limit, backend), root=root)
        times: dict[int, list[float]] = {n: [] for n in workers}
        cells_phase: dict[int, list[float]] = {n: [] for n in workers}
        work: dict[int, list[float]] = {n: [] for n in workers}
        tables = set()
        for k in range(repeats):
            for n in workers:
                out = root / f"workers-{n}-{k}"
                start = time.perf_counter()
                result = run_study(spec, out, executor="process", workers=n)
                times[n].append(time.perf_counter() - start)
                cells_phase[n].append(result.summary["timing"]["cells_wall_s"])
                if not result.complete:
                    raise RuntimeError(f"bench study failed: {result.failures}")
                work[n].append(
                    sum(json.loads(p.read_text())["wall_s"] for p in (out / "cells").iterdir())
                )
                tables.add((out / "results.csv").read_bytes())
        median = {n: float(np.median(t)) for n, t in times.items()}
        return {
            "backend": backend,
            "cells": cells,
            "games_per_cell": games,
            "repeats": repeats,
            "wall_s": median,
            "all_wall_s": times,
            "cells_wall_s": {n: float(np.median(t)) for n, t in cells_phase.items()},
            "cell_work_s": {n: float(np.median(t)) for n, t in work.items()},
            "ratio": median[workers[-1]] / median[workers[0]],
            "identical_tables": len(tables) == 1,
        }


def build_parser() -> argparse.ArgumentParser:
    parser = script_parser(__doc__)
    parser.add_argument("--cells", type=positive_int, default=8, help="cells of the study")
    parser.add_argument("--games", type=positive_int, default=24, help="games per cell")
    parser.add_argument(
        "--repeats",
        type=positive_int,
        default=3,
        help="runs of the study per worker count, interleaved (the median is kept)",
    )
    parser.add_argument(
        "--backend",
        choices=["physics", "kinematic"],
        default="physics",
        help="physics: frozen-table games on the robots; kinematic: online sessions on the model",
    )
    return parser


def main(argv: list[str] | None = None) -> None:
    args = build_parser().parse_args(argv)
    f = run(args.cells, args.games, repeats=args.repeats, backend=args.backend)
    what = (
        "physics games (frozen table vs optimal guard)"
        if args.backend == "physics"
        else "kinematic games (online sessions vs optimal guard)"
    )
    print(
        f"study of {f['cells']} cells x {f['games_per_cell']} {what}, process executor, "
        f"{os.cpu_count()} cores, median of {f['repeats']} interleaved runs"
    )
    for n, wall in f["wall_s"].items():
        runs = ", ".join(f"{t:.2f}" for t in f["all_wall_s"][n])
        print(
            f"  {n} worker{'s' if n > 1 else ' '}: {wall:7.2f} s wall ({runs}); cells phase "
            f"{f['cells_wall_s'][n]:.2f} s; cell work {f['cell_work_s'][n]:.2f} s"
        )
    print(f"  ratio 2 / 1 workers: {f['ratio']:.3f}   (target <= 0.6)")
    print(f"  identical result tables: {f['identical_tables']}")


if __name__ == "__main__":
    main()
