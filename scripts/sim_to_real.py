"""Sim-to-real (paper 7.1): kinematic-trained Q-tables played on the kinematic model and on
the physics robots, calibrated and uncalibrated drive, 10 games each, beside the paper.

Trains the two tables first (paper preset, 10 x 400 epochs; the run with the median final
payoff is used, as the paper used one representative table, its Figs. 9/13) unless
``--qtable-optimal``/``--qtable-irrational`` are given.

    python scripts/sim_to_real.py [--games 10] [--seed 0] [--out runs/sim-to-real]
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

from learning.evaluate import sim_to_real
from learning.qtable import QTable, load_qtable
from learning.study import preset, run_study

PAPER = {
    "kinematic-optimal": "4.43 (simulation)",
    "physics-optimal": "4.7 +- 0.5 (lab robots)",
    "kinematic-irrational": "reaches (simulation)",
    "physics-irrational": "always reached, < 2 (lab robots)",
}


def tables(seed: int, paths: dict[str, Path | None], runs: int, epochs: int) -> dict[str, QTable]:
    """The given tables, or the median run's of a fresh study per guard."""
    out = {}
    for guard, path in paths.items():
        if path is not None:
            out[guard] = load_qtable(path)
            continue
        result = run_study(preset("paper", guard=guard, seed=seed, runs=runs, epochs=epochs))
        out[guard] = result.median_table()
    return out


def run(
    games: int = 10,
    seed: int = 0,
    out: Path | None = None,
    paths: dict[str, Path | None] | None = None,
    runs: int = 10,
    epochs: int = 400,
) -> dict[str, dict]:
    """Evaluate; return ``{"SETUP-GUARD": summary}``."""
    paths = paths or {"optimal": None, "irrational": None}
    return sim_to_real(tables(seed, paths, runs, epochs), games, seed, out)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--games", type=int, default=10)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--out", type=Path, default=Path("runs/sim-to-real"))
    parser.add_argument("--qtable-optimal", type=Path)
    parser.add_argument("--qtable-irrational", type=Path)
    args = parser.parse_args()
    start = time.perf_counter()
    paths = {"optimal": args.qtable_optimal, "irrational": args.qtable_irrational}
    results = run(args.games, args.seed, args.out, paths)
    print(f"{'setup':34s} {'payoff':>16s} {'reached':>8s}   paper")
    for key, s in results.items():
        print(
            f"{key:34s} {s['mean']:7.3f} +- {s['std']:5.3f} {s['reached']:4d}/{s['games']:<3d}"
            f"   {PAPER.get(key, '-')}"
        )
    print(f"({time.perf_counter() - start:.1f} s; figures in {args.out}/)")


if __name__ == "__main__":
    main()
