"""Learned invader teams (one shared table) against the pairwise-NE benchmark team.

For 2v2 and 3v2 against the optimal (assignment) guard team, on the kinematic model: both
learners (FQL, preset paper; the actor-critic, preset improved) train a team sharing one
table (docs/rules.md §6) in independent training runs, one per held-out evaluation seed
(100..109, never used to tune anything), each run one simulation of the preset's epochs. Each
final table is then played greedily by the whole team from the team's default starts against
the optimal guard team. Printed per shape and learner: the mean team payoff with its 95 % t
interval over the runs, the invaders that reached (summed over the runs), and beside them the
pairwise-NE team's game from the same starts (the baseline, played in this process) and the
learned teams' ratio to it. The NE team is a benchmark built from the two-player equilibrium,
not a proven equilibrium of the team game.

    python scripts/measure/team_learning.py [--quick] [--epochs E] [--workers W]
"""

from __future__ import annotations

import argparse
import os
import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import replace
from functools import partial

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

from learning.cli.common import positive_int, script_parser
from learning.presets import EVALUATION_SEEDS, preset
from learning.train.run import run_simulation, simulation_seeds
from learning.train.team import greedy_team_games, team_benchmark
from sim.util.stats import format_interval, mean_interval

SHAPES = ("2v2", "3v2")
LEARNERS = (("FQL (paper)", "paper"), ("actor-critic (improved)", "improved"))
GUARD = "optimal"
QUICK_SEEDS = EVALUATION_SEEDS[:3]
QUICK_EPOCHS = 10


def _one_run(name: str, teams: str, seed: int, epochs: int | None = None) -> tuple[float, int]:
    """Train one team from ``seed``; its final table greedy vs the guard team."""
    config = preset(name, teams=teams, guard=GUARD, runs=1, seed=seed)
    if epochs is not None:
        config = replace(config, epochs=epochs)
    sim = run_simulation(config, 0, simulation_seeds(config)[0])
    record = greedy_team_games(config.table(sim), teams, GUARD, 1, 0)[0]
    return record.team_payoff, record.reached


def run(seeds: tuple[int, ...], epochs: int | None, workers: int) -> dict:
    """Every shape and learner over ``seeds``; the figures as a dict."""
    figures: dict = {}
    with ThreadPoolExecutor(max_workers=workers) as pool:
        for teams in SHAPES:
            ne = team_benchmark(teams, GUARD)
            rows = {}
            for label, name in LEARNERS:
                start = time.perf_counter()
                runs = list(pool.map(partial(_one_run, name, teams, epochs=epochs), seeds))
                payoffs = [p for p, _ in runs]
                rows[label] = {
                    "payoff": mean_interval(payoffs),
                    "reached": sum(r for _, r in runs),
                    "wall_s": time.perf_counter() - start,
                }
            figures[teams] = {"ne_payoff": ne.team_payoff, "ne_reached": ne.reached, "rows": rows}
    return figures


def build_parser() -> argparse.ArgumentParser:
    parser = script_parser(__doc__)
    parser.add_argument(
        "--quick",
        action="store_true",
        help=f"a smoke run: seeds {QUICK_SEEDS[0]}..{QUICK_SEEDS[-1]}, {QUICK_EPOCHS} epochs",
    )
    parser.add_argument(
        "--epochs",
        type=positive_int,
        help=f"epochs per training run (default: the preset's; --quick: {QUICK_EPOCHS})",
    )
    parser.add_argument(
        "--workers", type=positive_int, default=os.cpu_count() or 1, help="training threads"
    )
    return parser


def main(argv: list[str] | None = None) -> None:
    args = build_parser().parse_args(argv)
    seeds = QUICK_SEEDS if args.quick else EVALUATION_SEEDS
    epochs = args.epochs or (QUICK_EPOCHS if args.quick else None)
    figures = run(seeds, epochs, args.workers)
    budget = f"{epochs} epochs" if epochs else "the presets' epochs"
    print(
        f"learned teams (one shared table) vs the {GUARD} guard team, kinematic model, "
        f"default team starts; {len(seeds)} training runs per row on held-out seeds "
        f"{seeds[0]}..{seeds[-1]}, {budget}"
    )
    print("team payoff [units]: mean +- 95 % t half width over the runs (invaders minimise it)")
    print("(pairwise-NE team: a benchmark from the two-player equilibrium, not an equilibrium")
    print(" of the team game; its game from the same starts is deterministic)")
    for teams, f in figures.items():
        n = int(teams.split("v")[0])
        print(
            f"  {teams}  pairwise-NE team          : {f['ne_payoff']:.3f} "
            f"(reached {f['ne_reached']} / {n})"
        )
        for label, row in f["rows"].items():
            ratio = row["payoff"]["mean"] / f["ne_payoff"]
            print(
                f"  {teams}  {label:25s}: {format_interval(row['payoff'], 3)}, reached "
                f"{row['reached']} / {n * len(seeds)}, ratio to NE {ratio:.3f} "
                f"({row['wall_s']:.0f} s)"
            )


if __name__ == "__main__":
    main()
