"""The team game (docs/rules.md §6): speed of its compiled loop and the team benchmark.

1. Speed: the compiled 2v2 team loop (NE invaders vs the assignment guards, default starts)
   beside today's compiled 1v1 loop (NE vs optimal, (5, 5) vs (5, 25)), in the same process:
   control steps per second, and invader control steps per second (a 2v2 step moves two
   invaders), whose ratio to the 1v1 figure has a target of at least 40 %; the ratio of the
   plain control steps per second is printed beside it. And the team loop playing that very
   1v1 game: at 90 % of the 1v1 loop's speed or more it could serve the two-player game.
2. The team benchmark from the default starts, for 2v1, 1v2, 2v2, 3v2, 2v3, 3v3: team payoff
   (the mean of the invaders' distances to T) and how many reached, pairwise-NE and straight
   invaders against both guard teams. The NE invaders are a benchmark, not a proven
   equilibrium of the team game.
3. The assignment guards against the nearest-chase guards, NE invaders, over ``--games``
   random starts per shape (the whole arena under the start rules, headings 0, drawn from
   ``numpy.random.default_rng(--seed)``; both guard teams play the same starts): mean team
   payoff with its 95 % t interval, the paired difference with its interval, and the
   invaders that reached.

    python scripts/bench/team.py [--seconds 2] [--games 100] [--seed 0]
"""

from __future__ import annotations

import argparse
import math
import os
import time

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numpy as np

from learning.cli.common import script_parser
from learning.kernels.pair import CompiledGames
from sim.core.config import GameConfig
from sim.core.policies import GUARD_IRRATIONAL, GUARD_OPTIMAL, INVADER_NE, Pose
from sim.team.game import CompiledTeamGames
from sim.team.rules import TeamConfig, draw_team_starts
from sim.util.stats import format_interval, mean_interval

ROUNDS = 5
"""Alternating measurement rounds of each loop; the best round of each is reported."""
SHAPES = ((2, 1), (1, 2), (2, 2), (3, 2), (2, 3), (3, 3))
PAIRS = (
    ("ne", "optimal"),
    ("ne", "irrational"),
    ("straight", "optimal"),
    ("straight", "irrational"),
)


def _rate(play_one, seconds: float) -> tuple[float, int]:
    steps = games = 0
    start = time.perf_counter()
    while True:
        steps += play_one()
        games += 1
        elapsed = time.perf_counter() - start
        if elapsed >= seconds:
            return steps / elapsed, games


def speed(seconds: float, config: GameConfig) -> dict[str, float]:
    """Control steps per second of the 1v1 and the 2v2 compiled loops, about ``seconds`` each.

    Each loop's figure is the best of :data:`ROUNDS` alternating rounds.
    """
    one = CompiledGames(config)
    i0, g0 = Pose(5.0, 5.0, 0.0), Pose(5.0, 25.0, 0.0)
    one.play(INVADER_NE, GUARD_OPTIMAL, i0, g0)  # load or build the compiled code first
    team = TeamConfig("2v2", game=config)
    inv0, grd0 = team.start_arrays()
    games = CompiledTeamGames(config)

    def play_2v2() -> int:
        return games.play_arrays(INVADER_NE, GUARD_OPTIMAL, inv0.copy(), grd0.copy())[2]

    one_inv, one_grd = np.array([[5.0, 5.0, 0.0]]), np.array([[5.0, 25.0, 0.0]])

    def play_team_1v1() -> int:
        return games.play_arrays(INVADER_NE, GUARD_OPTIMAL, one_inv.copy(), one_grd.copy())[2]

    play_2v2()
    play_team_1v1()
    # Alternating short rounds, the best of each: on a shared machine a burst of other work
    # then slows one round of each loop rather than one loop's whole measurement.
    rate_1v1 = rate_2v2 = rate_team_1v1 = 0.0
    n_1v1 = n_2v2 = 0
    for _ in range(ROUNDS):
        r, k = _rate(lambda: one.play(INVADER_NE, GUARD_OPTIMAL, i0, g0)[1], seconds / ROUNDS)
        rate_1v1, n_1v1 = max(rate_1v1, r), n_1v1 + k
        r, k = _rate(play_2v2, seconds / ROUNDS)
        rate_2v2, n_2v2 = max(rate_2v2, r), n_2v2 + k
        rate_team_1v1 = max(rate_team_1v1, _rate(play_team_1v1, seconds / ROUNDS)[0])
    return {
        "team_1v1_steps_per_s": rate_team_1v1,
        "ratio_team_1v1": rate_team_1v1 / rate_1v1,
        "1v1_steps_per_s": rate_1v1,
        "2v2_steps_per_s": rate_2v2,
        "2v2_invader_steps_per_s": 2.0 * rate_2v2,
        "ratio_per_invader": 2.0 * rate_2v2 / rate_1v1,
        "ratio_per_step": rate_2v2 / rate_1v1,
        "1v1_games": n_1v1,
        "2v2_games": n_2v2,
    }


def default_starts(config: GameConfig) -> dict[tuple[int, int], dict[tuple[str, str], tuple]]:
    """``(team payoff [units], reached, N)`` of every shape and pair from the default starts."""
    games = CompiledTeamGames(config)
    table = {}
    for n, m in SHAPES:
        team = TeamConfig(f"{n}v{m}", game=config)
        table[n, m] = {}
        for invaders, guards in PAIRS:
            rec = games.play(team, invaders, guards)
            table[n, m][invaders, guards] = (rec.team_payoff, rec.reached, n)
    return table


def random_starts(games_per_shape: int, seed: int, config: GameConfig) -> dict:
    """Assignment vs nearest-chase guards, NE invaders, on the same random starts per shape."""
    rng = np.random.default_rng(seed)
    games = CompiledTeamGames(config)
    out = {}
    for n, m in SHAPES:
        values = {GUARD_OPTIMAL: [], GUARD_IRRATIONAL: []}
        reached = dict.fromkeys(values, 0)
        for _ in range(games_per_shape):
            inv, grd = draw_team_starts(rng, n, m, config)
            inv0, grd0 = np.array(inv).reshape(-1, 3), np.array(grd).reshape(-1, 3)
            for guard in values:
                value, count, _ = games.play_arrays(INVADER_NE, guard, inv0.copy(), grd0.copy())
                values[guard].append(value)
                reached[guard] += count
        diff = np.array(values[GUARD_OPTIMAL]) - np.array(values[GUARD_IRRATIONAL])
        out[n, m] = {
            "optimal": mean_interval(values[GUARD_OPTIMAL]),
            "irrational": mean_interval(values[GUARD_IRRATIONAL]),
            "difference": mean_interval(diff),
            "reached_optimal": reached[GUARD_OPTIMAL],
            "reached_irrational": reached[GUARD_IRRATIONAL],
            "invaders": n * games_per_shape,
        }
    return out


def run(seconds: float = 2.0, games: int = 100, seed: int = 0) -> dict:
    """Every figure the script prints, as a dict."""
    config = GameConfig()
    return {
        "speed": speed(seconds, config),
        "default_starts": default_starts(config),
        "random_starts": random_starts(games, seed, config),
        "games": games,
        "seed": seed,
    }


def build_parser() -> argparse.ArgumentParser:
    parser = script_parser(__doc__)
    parser.add_argument("--seconds", type=float, default=2.0, help="time per loop [s]")
    parser.add_argument("--games", type=int, default=100, help="random starts per shape")
    parser.add_argument("--seed", type=int, default=0, help="seed of the random starts")
    return parser


def main(argv: list[str] | None = None) -> None:
    args = build_parser().parse_args(argv)
    f = run(args.seconds, args.games, args.seed)
    s = f["speed"]
    print(
        f"speed, compiled loops, one core (NE invaders vs assignment / optimal guards; "
        f"best of {ROUNDS} alternating rounds)"
    )
    print(f"  1v1 loop, (5,5) vs (5,25)   : {s['1v1_steps_per_s']:>12,.0f} steps/s")
    print(f"  2v2 team loop, default starts: {s['2v2_steps_per_s']:>12,.0f} steps/s")
    print(
        f"  2v2, per invader             : {s['2v2_invader_steps_per_s']:>12,.0f} invader steps/s"
    )
    print(f"  1v1 through the team loop    : {s['team_1v1_steps_per_s']:>12,.0f} steps/s")
    serves = "it could serve 1v1" if s["ratio_team_1v1"] >= 0.9 else "the 1v1 loop stays"
    print(
        f"  team loop on 1v1 / 1v1 loop  : {100 * s['ratio_team_1v1']:>11.1f} % "
        f"(>= 90 % to replace the 1v1 loop: {serves})"
    )
    verdict = "met" if s["ratio_per_invader"] >= 0.4 else "NOT met"
    print(
        f"  2v2 per invader / 1v1       : {100 * s['ratio_per_invader']:>11.1f} % "
        f"(target >= 40 %: {verdict}; per control step {100 * s['ratio_per_step']:.1f} %)"
    )
    print()
    print("team benchmark from the default starts: team payoff [units] (reached / N)")
    print("(NE invaders: the pairwise-NE benchmark, not a proven equilibrium of the team game;")
    print(" optimal guards: the assignment by pairwise values; irrational: nearest chase)")
    print(f"  {'shape':<7}" + "".join(f"{f'{i} vs {g}':<24}" for i, g in PAIRS).rstrip())
    for (n, m), row in f["default_starts"].items():
        cells = "".join(f"{f'{v:.3f} ({r} / {k})':<24}" for v, r, k in row.values())
        print(f"  {f'{n}v{m}':<7}{cells}".rstrip())
    print()
    print(
        f"assignment vs nearest-chase guards, NE invaders, {f['games']} random starts per shape "
        f"(seed {f['seed']}, the same starts for both):"
    )
    print("  team payoff [units], mean +- 95 % t half width; difference = assignment - nearest")
    print(f"  {'shape':<6}{'assignment':<26}{'nearest chase':<26}{'difference':<26}reached")
    for (n, m), r in f["random_starts"].items():
        print(
            f"  {f'{n}v{m}':<6}{format_interval(r['optimal'], 3):<26}"
            f"{format_interval(r['irrational'], 3):<26}{format_interval(r['difference'], 3):<26}"
            f"{r['reached_optimal']} / {r['invaders']} vs {r['reached_irrational']} / "
            f"{r['invaders']}"
        )
    assert all(math.isfinite(r["optimal"]["mean"]) for r in f["random_starts"].values())


if __name__ == "__main__":
    main()
