"""Speed of a kinematic league: 6 invaders x 6 guards on the 200 arena starts (7,200 games).

The invaders are ``ne``, ``ne-r``, ``straight``, two actor-critic invader tables and an FQL
one; the guards ``optimal``, ``optimal-r``, ``irrational``, two actor-critic guard tables and
an FQL one, all trained here first (short runs: the bench times the league, not the tables).
Every pair runs in a compiled loop, an FQL table against an actor-critic one too. The league
is played on ``--workers`` threads (the compiled loops release the GIL) and on one; the
simple baseline is the plain per-step Python loop (:func:`sim.core.game.play_game`) on a sample of
the same league's games, in this process, scaled to the league's 7,200 (each sampled game
is checked to give the league's payoff).

    python scripts/bench/league.py [--workers 2] [--sample 60]
"""

from __future__ import annotations

import argparse
import os
import time

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

from learning.cli.common import positive_int, script_parser
from learning.experiments.judge import league as lg
from learning.presets import guard_preset, preset
from learning.train.guard import run_guard_simulations
from learning.train.run import run_training
from sim.core.backend import KinematicBackend
from sim.core.config import GameConfig
from sim.core.game import play_game
from sim.core.policies import FixedInvader, Guard

TARGET_S = 10.0
"""The league's wall-time target on 2 cores [s]."""


def tables(epochs: int, workers: int) -> tuple[list, list]:
    """Invader tables (two actor-critic, one FQL) and guard tables (the same), short runs."""
    inv = preset("improved", guard="optimal", runs=2, epochs=epochs, seed=7)
    invaders = [inv.table(s) for s in run_training(inv, workers=workers).simulations]
    fql = preset("paper", guard="optimal", runs=1, epochs=epochs, seed=7)
    invaders.append(fql.table(run_training(fql).simulations[0]))
    guards = []
    for name, runs in (("improved", 2), ("paper", 1)):
        grd = guard_preset(name, invader="ne", runs=runs, epochs=epochs, seed=7)
        guards += [grd.guard_table(s.guard, {}) for s in run_guard_simulations(grd, workers)]
    return invaders, guards


def plain_game(inv: lg.Entrant, grd: lg.Entrant, start: lg.Start, seed: int) -> float:
    """One game of the pair in the plain per-step Python loop (the baseline)."""
    game = GameConfig()
    rng_i, rng_g = lg.play_seeds(seed)
    invader = (
        FixedInvader(game, inv.strategy, compiled=False)
        if inv.table is None
        else inv.table.greedy_invader(game, rng_i)
    )
    guard = (
        Guard(game, grd.strategy, compiled=False)
        if grd.table is None
        else grd.table.greedy_guard(game, rng_g)
    )
    i0, g0 = start.pair
    return play_game(KinematicBackend(game), invader, guard, i0, g0).payoff


def run(
    workers: int = 2, sample: int = 60, epochs: int = 60, starts: int = 200
) -> dict[str, float]:
    """Train the tables, then time the league and the baseline; return the figures.

    ``starts`` keeps the arena set's first starts (a smaller league for a smoke test).
    """
    t = time.perf_counter()
    inv_tables, grd_tables = tables(epochs, workers)
    trained_s = time.perf_counter() - t
    invaders = lg.analytic("invader") + [
        lg.Entrant(f"{x.learner}-invader-{k}", "invader", None, x) for k, x in enumerate(inv_tables)
    ]
    guards = lg.analytic("guard") + [
        lg.Entrant(f"{x.learner}-guard-{k}", "guard", None, x) for k, x in enumerate(grd_tables)
    ]
    starts = lg.start_set("arena")[:starts]
    lg.play_league(invaders, guards, starts[:1], "arena")  # load the compiled code first
    t = time.perf_counter()
    league = lg.play_league(invaders, guards, starts, "arena", workers=workers)
    parallel_s = time.perf_counter() - t
    t = time.perf_counter()
    again = lg.play_league(invaders, guards, starts, "arena", workers=1)
    one_s = time.perf_counter() - t
    assert (again.payoffs == league.payoffs).all(), "threads changed a payoff"
    games = league.payoffs.size
    # The baseline: a spread sample of the league's games, pair and start cycling.
    cells = [(a, b, k) for a in range(6) for b in range(6) for k in range(len(starts))]
    picks = cells[:: max(1, len(cells) // sample)][:sample]
    t = time.perf_counter()
    for a, b, k in picks:
        value = plain_game(invaders[a], guards[b], starts[k], 0)
        assert abs(value - league.payoffs[a, b, k]) < 1e-9, "the plain loop disagrees"
    plain_per_game = (time.perf_counter() - t) / len(picks)
    # FQL against actor-critic tables: the mixed compiled loop, against the plain loop.
    mixed = [(5, 3), (5, 4), (3, 5), (4, 5)]
    few = starts[:20]
    t = time.perf_counter()
    for a, b in mixed:
        lg.play_league([invaders[a]], [guards[b]], few, "arena")
    mixed_per_game = (time.perf_counter() - t) / (len(few) * len(mixed))
    t = time.perf_counter()
    for a, b in mixed[:2]:
        plain_game(invaders[a], guards[b], starts[0], 0)
    mixed_plain_per_game = (time.perf_counter() - t) / 2
    return {
        "games": games,
        "starts": len(starts),
        "trained_s": trained_s,
        "league_s": parallel_s,
        "league_one_thread_s": one_s,
        "games_per_s": games / parallel_s,
        "plain_s_estimate": plain_per_game * games,
        "ratio": plain_per_game * games / parallel_s,
        "threads_speedup": one_s / parallel_s,
        "mixed_ms_per_game": 1e3 * mixed_per_game,
        "mixed_plain_ms_per_game": 1e3 * mixed_plain_per_game,
        "workers": workers,
    }


def build_parser() -> argparse.ArgumentParser:
    p = script_parser(__doc__)
    p.add_argument("--workers", type=positive_int, default=2, help="threads of the league")
    p.add_argument(
        "--sample", type=positive_int, default=60, help="games of the plain-loop baseline"
    )
    p.add_argument("--epochs", type=positive_int, default=60, help="epochs of each table")
    return p


def main(argv: list[str] | None = None) -> None:
    args = build_parser().parse_args(argv)
    f = run(args.workers, args.sample, args.epochs)
    print(
        f"kinematic league, 6 invaders x 6 guards (3 analytic, 2 actor-critic and 1 FQL table "
        f"each) on {f['starts']} arena starts: {f['games']:,} games (tables trained first in "
        f"{f['trained_s']:.1f} s)"
    )
    ok = "met" if f["league_s"] < TARGET_S else "NOT met"
    label = f"league on {f['workers']} threads"
    print(
        f"  {label:<22}: {f['league_s']:8.2f} s ({f['games_per_s']:,.0f} games/s; target < "
        f"{TARGET_S:.0f} s: {ok})"
    )
    print(
        f"  {'league on 1 thread':<22}: {f['league_one_thread_s']:8.2f} s (threads "
        f"{f['threads_speedup']:.2f} x)"
    )
    print(
        f"  {'plain per-step Python':<22}: {f['plain_s_estimate']:8.1f} s estimated from a sample "
        f"(ratio {f['ratio']:.0f} x)"
    )
    print(
        f"  FQL vs actor-critic tables: {f['mixed_ms_per_game']:.2f} ms/game compiled, "
        f"{f['mixed_plain_ms_per_game']:.1f} ms/game in the plain loop"
    )


if __name__ == "__main__":
    main()
