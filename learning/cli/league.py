"""``territory league``: every invader against every guard from every start of a start set."""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

from learning.cli import common

NAME = "league"
HELP = "cross-play: every invader against every guard from a start set"
DESCRIPTION = (
    "Play every invader (the analytic ne, ne-r, straight, and any invader table given) against "
    "every guard (optimal, optimal-r, irrational, and any guard table) greedily from every "
    "start of --starts; write league.csv (a row per pair and start), matrix.csv, matrix.png "
    "and summary.json (the cells, the best analytic responses, every learner's regret) to "
    "--out (docs/rules.md §8)."
)


def add(p: argparse.ArgumentParser) -> None:
    """Declare the options of ``territory league`` on ``p``."""
    from learning.experiments.judge.league import ANALYTIC_GUARDS, ANALYTIC_INVADERS, START_SETS

    p.add_argument(
        "--invaders",
        default=",".join(ANALYTIC_INVADERS),
        metavar="LIST",
        help=f"comma-separated invaders: {', '.join(ANALYTIC_INVADERS)} or table files (.npz); "
        "the analytic ones are always in (default: only them)",
    )
    p.add_argument(
        "--guards",
        default=",".join(ANALYTIC_GUARDS),
        metavar="LIST",
        help=f"comma-separated guards: {', '.join(ANALYTIC_GUARDS)} or guard table files; the "
        "analytic ones are always in (default: only them)",
    )
    p.add_argument(
        "--starts",
        choices=START_SETS,
        default="arena",
        help="test: the paper's test start; arena: 200 starts anywhere in the arena from a "
        "fixed stream no training draws from (default); contested: the arena starts the NE "
        "invader does not reach against the optimal guard",
    )
    p.add_argument(
        "--games",
        type=common.positive_int,
        metavar="N",
        help="play only the set's first N starts (on the robots: of those their chassis fit; "
        "default: all of them)",
    )
    common.add_teams(p, "the team game's analytic strategies and shared invader tables")
    common.add_seed(
        p,
        "tie-breaking of FQL tables (every game: the seed territory play --seed takes); on the "
        "robots start k is played with seed S + k (default: 0)",
    )
    common.add_out(p, "runs/league-STARTS")
    common.add_workers(
        p,
        "processes the physics games are shared out over, threads the kinematic ones (default: "
        "all cores; the games are the same whatever the number)",
    )
    common.add_backend_args(p, gui=False)
    p.add_argument("--force", action="store_true", help="replace an earlier league in --out")
    common.add_json(p)
    p.set_defaults(handler=_run_league)


def _run_league(args: argparse.Namespace) -> int:
    from learning.experiments.judge.league import (
        check_league_out,
        parse_entrants,
        play_league,
        robot_starts,
        start_set,
        write_league,
    )

    common.check_backend_args(args)
    if args.teams != "1v1" and args.backend != "kinematic":
        raise common.UsageError(f"--backend: --teams {args.teams} plays on the kinematic model")
    invaders = parse_entrants(args.invaders, "invader", args.teams)
    guards = parse_entrants(args.guards, "guard", args.teams)
    out = args.out or Path(f"runs/league-{args.starts}")
    check_league_out(out, args.force)
    params = common.physics_params_from_args(args) if args.backend == "physics" else None
    starts = start_set(args.starts, args.teams)
    extra: dict[str, int] = {}
    if args.backend == "physics":
        fitting = robot_starts(starts)
        if not fitting:
            raise common.UsageError(
                f"--starts {args.starts}: no start leaves every robot's chassis inside the walls"
            )
        if len(fitting) < len(starts):
            print(
                f"league: {len(starts) - len(fitting)} of {len(starts)} {args.starts} starts put "
                f"a robot's chassis through a wall; the robots play the other {len(fitting)}",
                file=sys.stderr,
            )
        extra["starts_through_a_wall"] = len(starts) - len(fitting)
        starts = fitting
    if args.games is not None:
        if args.games > len(starts):
            raise common.UsageError(
                f"--games: the {args.starts} set holds {len(starts)} starts"
                f"{' the robots fit' if extra else ''}; give 1..{len(starts)}"
            )
        starts = starts[: args.games]
    total = len(invaders) * len(guards) * len(starts)
    with common.Progress(total=total, unit="game", desc="league") as bar:
        league = play_league(
            invaders,
            guards,
            starts,
            args.starts,
            args.seed,
            args.backend,
            params,
            workers=args.workers or os.cpu_count() or 1,
            progress=bar.to,
            units=out / "units" if args.backend == "physics" else None,
        )
    record = write_league(league, out, args.force, extra)
    if args.json:
        common.print_json(record)
        return 0
    n = record["n_starts"]
    print(
        f"league on {args.starts} ({n} start{'' if n == 1 else 's'}, {args.teams}, "
        f"{args.backend}): "
        f"{len(invaders)} invaders x {len(guards)} guards, mean payoff per cell"
    )
    width = max(len(e.label) for e in invaders)
    print(" " * width + "".join(f"  {_head(g.label):>12}" for g in guards))
    by = {(c["invader"], c["guard"]): c for c in record["cells"]}
    for inv in invaders:
        row = "".join(f"  {by[(inv.label, g.label)]['mean']:12.3f}" for g in guards)
        print(f"{inv.label:<{width}}{row}")
    for r in record["regrets"]:
        b, n = r["to_best_analytic"], r["to_benchmark"]
        bench = "NE" if r["side"] == "invader" else "optimal"
        print(
            f"regret of {r['side']} {r['entrant']} vs {r['opponent']}: to the best analytic "
            f"{b['mean']:.3f} (p90 {b['p90']:.3f}, beats every analytic on "
            f"{100 * b['beats_every_analytic']:.0f} % of starts); to {bench} {n['mean']:.3f}"
        )
    print(f"wrote {out}/")
    return 0


def _head(label: str) -> str:
    return label if len(label) <= 12 else "…" + label[-11:]
