"""The actor-critic guard's schedule: a small grid searched on training seeds 41-43.

Each setting trains one actor-critic guard (decisions held 1 s, zero actor: the irrational
guard) against the NE invader from the paper's region for each seed in ``--seeds`` and prints
the mean final test payoff beside the optimal guard's (the guard maximises the payoff). The
seeds are declared in ``learning.presets.TUNING["improved-guard"]``; no reported figure may
come from them (the results script uses the held-out seeds 100-109).

    python scripts/search/tune_guard.py            # the search the preset was chosen by
    python scripts/search/tune_guard.py --quick    # two settings, 60 epochs
"""

from __future__ import annotations

import argparse
import itertools
import time
from dataclasses import replace

import numpy as np

from learning.cli.common import script_parser
from learning.facl import ACSchedule
from learning.train.guard import (
    GUARD_FACL,
    GuardTrainingConfig,
    fixed_payoff,
    run_guard_simulations,
)

SEEDS = (41, 42, 43)
"""The training root seeds of the search (declared in learning.presets.TUNING)."""
GRID = {
    "actor_rate0": (0.02, 0.04, 0.1),
    "sigma0": (0.3, 0.6, 1.0),
    "sigma_decay": (0.995, 0.999, 0.9995),
}
"""The schedule fields searched (actor and critic step sizes decay as slowly as sigma)."""


def settings(quick: bool) -> list[dict[str, float]]:
    """Every grid point (two with ``quick``)."""
    names = list(GRID)
    points = [dict(zip(names, v, strict=True)) for v in itertools.product(*GRID.values())]
    return points[:2] if quick else points


def run(epochs: int, seeds: tuple[int, ...], quick: bool, workers: int) -> list[dict]:
    """Train every setting on every seed; return one row per setting, best first."""
    rows = []
    for point in settings(quick):
        decay = point["sigma_decay"]
        schedule = replace(
            ACSchedule(),
            actor_rate0=point["actor_rate0"],
            sigma0=point["sigma0"],
            sigma_decay=decay,
            actor_decay=decay,
            critic_decay=decay,
        )
        finals = []
        for seed in seeds:
            config = GuardTrainingConfig(
                learner="facl", runs=1, epochs=epochs, seed=seed,
                facl=replace(GUARD_FACL, schedule=schedule),
            )  # fmt: skip
            finals += [s.test_payoffs[-1] for s in run_guard_simulations(config, workers)]
        rows.append({**point, "mean": float(np.mean(finals)), "finals": finals})
    return sorted(rows, key=lambda r: -r["mean"])


def build_parser() -> argparse.ArgumentParser:
    p = script_parser(__doc__)
    p.add_argument("--epochs", type=int, default=400, help="epochs per training run")
    p.add_argument("--quick", action="store_true", help="two settings at 60 epochs (a smoke run)")
    p.add_argument("--workers", type=int, default=2, help="threads")
    return p


def main(argv: list[str] | None = None) -> None:
    args = build_parser().parse_args(argv)
    epochs = 60 if args.quick else args.epochs
    start = time.perf_counter()
    rows = run(epochs, SEEDS, args.quick, args.workers)
    baseline = fixed_payoff("ne", "optimal")
    print(f"actor-critic guard vs NE invader, {epochs} epochs, seeds {SEEDS} (tuning seeds)")
    print(f"optimal guard (baseline): {baseline:.3f}")
    for r in rows:
        finals = " ".join(f"{v:.3f}" for v in r["finals"])
        print(
            f"  actor {r['actor_rate0']:<5g} sigma0 {r['sigma0']:<4g} decay {r['sigma_decay']:<6g}"
            f" mean {r['mean']:.3f} (ratio to optimal {r['mean'] / baseline:.3f})  [{finals}]"
        )
    print(f"wall {time.perf_counter() - start:.0f} s (machine shared with other jobs)")


if __name__ == "__main__":
    main()
