"""The actor-critic invader's schedule for starts anywhere: a small grid on seeds 44-46.

Each setting trains one actor-critic invader per seed in ``SEEDS`` against the optimal guard
from the whole arena (``--region arena``) and measures its regret to the NE invader from
``--games`` arena starts of the same seed (a stream training never draws from). The seeds are
declared in ``learning.presets.TUNING["improved-arena"]``; reported figures come from the
held-out seeds 100-109 (``scripts/measure/learning_guards.py``).

    python scripts/search/tune_arena.py            # the search the preset was chosen by
    python scripts/search/tune_arena.py --quick    # two settings, short runs
"""

from __future__ import annotations

import argparse
import time
from dataclasses import replace

import numpy as np

from learning.cli.common import script_parser
from learning.experiments.judge.regret import regret_from_arena
from learning.facl import ACSchedule, FACLConfig
from learning.train.config import TrainingConfig
from learning.train.run import run_training
from sim.core.starts import ARENA_REGION

SEEDS = (44, 45, 46)
"""Training root seeds (and arena-start seeds) of the search."""
GRID = [
    (epochs, decay, actor)
    for epochs, decay in ((400, 0.995), (1200, 0.998), (2000, 0.999), (2000, 0.9995))
    for actor in (0.04, 0.1)
]
"""``(epochs, per-game decay of every step size and the exploration, actor step size)``."""


def run(games: int, quick: bool, workers: int) -> list[dict]:
    """Every setting on every seed; one row per setting, the lowest mean regret first."""
    rows = []
    for epochs, decay, actor in GRID[:2] if quick else GRID:
        epochs = 20 if quick else epochs
        schedule = replace(
            ACSchedule(), actor_rate0=actor, actor_decay=decay, critic_decay=decay,
            sigma_decay=decay,
        )  # fmt: skip
        means, p90s = [], []
        for seed in SEEDS:
            config = TrainingConfig(
                guard="optimal", runs=1, epochs=epochs, seed=seed, learner="facl",
                facl=replace(FACLConfig(), schedule=schedule), region=ARENA_REGION,
            )  # fmt: skip
            result = run_training(config, workers=workers)
            r = regret_from_arena(config.table(result.simulations[0]), "optimal", games, seed)
            means.append(r["regret"]["mean"])
            p90s.append(r["regret"]["p90"])
        rows.append(
            {"epochs": epochs, "decay": decay, "actor": actor, "mean": float(np.mean(means)),
             "p90": float(np.mean(p90s))}
        )  # fmt: skip
    return sorted(rows, key=lambda r: r["mean"])


def build_parser() -> argparse.ArgumentParser:
    p = script_parser(__doc__)
    p.add_argument("--games", type=int, default=100, help="arena starts per regret")
    p.add_argument("--quick", action="store_true", help="two settings, 20 epochs (a smoke run)")
    p.add_argument("--workers", type=int, default=2, help="threads")
    return p


def main(argv: list[str] | None = None) -> None:
    args = build_parser().parse_args(argv)
    start = time.perf_counter()
    rows = run(args.games, args.quick, args.workers)
    straight = np.mean(
        [regret_from_arena("straight", "optimal", args.games, s)["regret"]["mean"] for s in SEEDS]
    )
    print(f"actor-critic invader, arena region, seeds {SEEDS} (tuning seeds), {args.games} starts")
    print(f"straight invader (baseline): mean regret {straight:.3f}")
    for r in rows:
        print(
            f"  epochs {r['epochs']:<5} decay {r['decay']:<6g} actor {r['actor']:<5g} "
            f"mean regret {r['mean']:.3f} p90 {r['p90']:.3f}"
        )
    print(f"wall {time.perf_counter() - start:.0f} s (machine shared with other jobs)")


if __name__ == "__main__":
    main()
