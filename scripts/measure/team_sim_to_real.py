"""The team's sim-to-real gap: 2v2 tables trained on the model, played on the robots.

For each learner (FQL, preset paper; the actor-critic, preset improved) one 2v2 team trains a
shared table on the kinematic model from each held-out seed (100..109, never used to tune
anything), as ``scripts/measure/team_learning.py`` trains them. Each final table is then played
greedily by both invaders from the team's default starts against the optimal (assignment)
guard team: once on the model (deterministic) and ``--games`` times on the robots (the
physics team backend with the calibrated lab's start jitter and tracker noise; game ``k`` of
table ``t`` draws from child ``k`` of the table's seed). Printed per learner: the mean team
payoff on the model and on the robots over the tables with 95 % t intervals, the per-table
gap (robots minus model) with its interval, and beside them the pairwise-NE team on both.

    python scripts/measure/team_sim_to_real.py [--quick] [--games 5] [--workers 2]
"""

from __future__ import annotations

import argparse
import os
from concurrent.futures import ProcessPoolExecutor
from dataclasses import replace

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numpy as np

from learning.cli.common import positive_int, script_parser
from learning.kernels.team import TeamACL, TeamFQL, play_team_learning_game
from learning.presets import EVALUATION_SEEDS, preset
from learning.qtable import ACTable
from learning.train.run import run_simulation, simulation_seeds
from learning.train.team import greedy_team_games, table_arrays, team_test_starts
from sim.core.config import GameConfig
from sim.registry import make_team_backend
from sim.team.game import TeamGuards, play_team_game
from sim.team.rules import TeamConfig
from sim.util.stats import format_interval, mean_interval

TEAMS = "2v2"
GUARD = "optimal"
LEARNERS = (("FQL (paper)", "paper"), ("actor-critic (improved)", "improved"))
QUICK_SEEDS = EVALUATION_SEEDS[:3]
QUICK_EPOCHS = 10


def _robot_games(table, seed: int, games: int, config: GameConfig) -> list[float]:
    """``games`` greedy team games of ``table`` on the robots; their team payoffs [units]."""
    arrays, greedy, _ = table_arrays(table)
    inv, grd = team_test_starts(TEAMS, config)
    # One world for every game; each game draws from its own generator (use_rng).
    backend = make_team_backend("physics", config, TEAMS, rng=np.random.default_rng(seed))
    payoffs = []
    try:
        for child in np.random.SeedSequence(seed).spawn(games):
            invader_rng, world_rng = (np.random.default_rng(s) for s in child.spawn(2))
            backend.use_rng(world_rng)
            if isinstance(table, ACTable):
                learners = TeamACL(*arrays, table.rule_base, greedy, config, invader_rng)
            else:
                learners = TeamFQL(*arrays, table.rule_base, greedy, config, invader_rng)
            guards = TeamGuards(config, GUARD)
            record = play_team_learning_game(backend, learners, guards, inv.copy(), grd.copy())
            payoffs.append(record.team_payoff)
    finally:
        backend.close()
    return payoffs


def one_table(name: str, seed: int, epochs: int | None, games: int) -> dict:
    """Train one 2v2 team from ``seed``; its table greedy on the model and on the robots."""
    config = preset(name, teams=TEAMS, guard=GUARD, runs=1, seed=seed)
    if epochs is not None:
        config = replace(config, epochs=epochs)
    table = config.table(run_simulation(config, 0, simulation_seeds(config)[0]))
    model = greedy_team_games(table, TEAMS, GUARD, 1, 0)[0].team_payoff
    robots = _robot_games(table, seed, games, GameConfig())
    return {"model": model, "robots": float(np.mean(robots)), "games": robots}


def ne_team(games: int, seed: int) -> dict:
    """The pairwise-NE team on the model and on the robots (the same game seeds' draws)."""
    config = GameConfig()
    team = TeamConfig(TEAMS, game=config)
    model = play_team_game(team, "ne", GUARD).team_payoff
    backend = make_team_backend("physics", config, TEAMS, rng=np.random.default_rng(seed))
    robots = []
    try:
        for child in np.random.SeedSequence(seed).spawn(games):
            backend.use_rng(np.random.default_rng(child.spawn(2)[1]))
            robots.append(play_team_game(team, "ne", GUARD, backend=backend).team_payoff)
    finally:
        backend.close()
    return {"model": model, "robots": robots}


def build_parser() -> argparse.ArgumentParser:
    parser = script_parser(__doc__)
    parser.add_argument(
        "--quick",
        action="store_true",
        help=f"a smoke run: seeds {QUICK_SEEDS[0]}..{QUICK_SEEDS[-1]}, {QUICK_EPOCHS} epochs, "
        "1 robot game a table",
    )
    parser.add_argument(
        "--games", type=positive_int, default=5, help="robot games per table (and for NE)"
    )
    parser.add_argument(
        "--workers", type=positive_int, default=os.cpu_count() or 1, help="processes"
    )
    return parser


def main(argv: list[str] | None = None) -> None:
    args = build_parser().parse_args(argv)
    seeds = QUICK_SEEDS if args.quick else EVALUATION_SEEDS
    epochs = QUICK_EPOCHS if args.quick else None
    games = 1 if args.quick else args.games
    with ProcessPoolExecutor(args.workers) as pool:
        jobs = {
            label: [pool.submit(one_table, name, s, epochs, games) for s in seeds]
            for label, name in LEARNERS
        }
        ne = pool.submit(ne_team, games * 2, EVALUATION_SEEDS[0]).result()
        rows = {label: [j.result() for j in js] for label, js in jobs.items()}
    print(
        f"{TEAMS} sim-to-real vs the {GUARD} guard team, default team starts: tables trained "
        f"on the model ({len(seeds)} runs per learner, held-out seeds {seeds[0]}..{seeds[-1]}, "
        f"{f'{epochs} epochs' if epochs else 'the presets epochs'}), each played greedily once "
        f"on the model and {games} times on the robots (start jitter, tracker noise)"
    )
    print("team payoff [units]: mean +- 95 % t half width over the tables; gap = robots - model")
    print(
        f"  pairwise-NE team      : model {ne['model']:.3f}; robots "
        f"{format_interval(mean_interval(ne['robots']), 3)} over {len(ne['robots'])} games"
    )
    for label, results in rows.items():
        model = [r["model"] for r in results]
        robots = [r["robots"] for r in results]
        gaps = [b - a for a, b in zip(model, robots, strict=True)]
        print(
            f"  {label:22s}: model {format_interval(mean_interval(model), 3)}; robots "
            f"{format_interval(mean_interval(robots), 3)}; gap "
            f"{format_interval(mean_interval(gaps), 3)}"
        )


if __name__ == "__main__":
    main()
