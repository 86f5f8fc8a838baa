"""``territory evaluate``: a Q-table played greedily for several games (the sim-to-real test)."""

from __future__ import annotations

import argparse
import os
from pathlib import Path

from learning.cli import common, guards

NAME = "evaluate"
HELP = "play a Q-table greedily for several games (sim-to-real test)"
DESCRIPTION = (
    "Play a trained Q-table without learning for --games games from invader "
    "(5, 5) vs guard (5, 25) on the chosen backend (paper 7.1); write games.csv, "
    "trajectories.png (all games overlaid) and summary.json to --out."
)


def add(p: argparse.ArgumentParser) -> None:
    """Declare the options of ``territory evaluate`` on ``p``."""
    from sim.core.policies import FIXED_INVADERS

    p.add_argument(
        "--qtable", type=Path, metavar="FILE", help="the invader's Q-table (.npz); or --invader"
    )
    p.add_argument(
        "--invader",
        choices=sorted(FIXED_INVADERS),
        help="a fixed invader instead of --qtable (e.g. ne against a learned --guard table)",
    )
    common.add_guard(p, table=True)
    common.add_teams(p, "every invader plays the table, against the guard team")
    p.add_argument(
        "--starts",
        choices=["test", "arena", "contested"],
        default="test",
        help="test: every game from the test starts (default); arena: the league's 200 starts "
        "anywhere in the arena (a fixed stream no training draws from); contested: those the NE "
        "invader does not reach against the optimal guard. arena and contested are judged by "
        "the regret to the best analytic invader per start, against optimal and optimal-r",
    )
    p.add_argument(
        "--games",
        type=common.positive_int,
        help="games (default: 10 from the test starts; the whole set from arena or contested, "
        "else its first N starts)",
    )
    common.add_seed(p)
    common.add_out(p, "runs/evaluate-BACKEND-GUARD")
    common.add_workers(
        p,
        "processes the games are shared out over (default: all cores; the games are "
        "the same whatever the number)",
    )
    common.add_backend_args(p, gui=False)
    p.add_argument(
        "--force", action="store_true", help="replace an earlier evaluation already in --out"
    )
    common.add_json(p)
    p.set_defaults(handler=_run_evaluate)


def _run_evaluate(args: argparse.Namespace) -> int:
    from learning.experiments.judge.evaluate import (
        check_evaluation_out,
        evaluate_table,
        write_evaluation,
    )
    from learning.qtable import load_qtable

    common.check_backend_args(args)
    if args.teams != "1v1":
        for flag, given in (("--invader", args.invader), ("--guard-qtable", args.guard_qtable)):
            if given is not None:
                raise common.UsageError(f"{flag}: not with --teams {args.teams}")
        args.games = 10 if args.games is None else args.games
        if args.starts != "test" or args.qtable is None:
            flag = "--starts" if args.starts != "test" else "--qtable"
            raise common.UsageError(
                f"{flag}: --teams {args.teams} plays a --qtable from the test starts"
            )
        return _run_team_evaluate(args)
    if (args.qtable is None) == (args.invader is None):
        raise common.UsageError("--qtable: give the invader's Q-table or --invader NAME (one)")
    table = load_qtable(args.qtable) if args.qtable is not None else args.invader
    guard_table = guards.guard_table_from_args(args)
    if args.starts != "test":
        return guards.run_regret(args, table, guard_table)
    args.games = 10 if args.games is None else args.games
    params = common.physics_params_from_args(args) if args.backend == "physics" else None
    out = args.out or Path(f"runs/evaluate-{args.backend}-{args.guard}")
    check_evaluation_out(out, args.force)
    with common.Progress(total=args.games, unit="game", desc="evaluate") as bar:
        evaluation = evaluate_table(
            table,
            args.guard,
            args.backend,
            args.games,
            args.seed,
            params,
            progress=bar.to,
            workers=args.workers or os.cpu_count() or 1,
            guard_table=guard_table,
        )
    summary = write_evaluation(evaluation, out)
    summary["qtable"] = str(args.qtable) if args.qtable is not None else None
    summary["invader"] = args.invader or "table"
    summary["guard_qtable"] = str(args.guard_qtable) if args.guard_qtable is not None else None
    if args.json:
        common.print_json(summary)
    else:
        print(
            f"{args.games} games on the {args.backend} backend vs the {args.guard} guard: "
            f"payoff {summary['mean']:.3f} +- {summary['std']:.3f}, "
            f"{summary['reached']} reached"
        )
        print(f"wrote {out}/")
    return 0


def _run_team_evaluate(args: argparse.Namespace) -> int:
    """``territory evaluate --teams NvM``: the table shared by the invader team (kinematic)."""
    from learning.experiments.judge.evaluate import check_evaluation_out
    from learning.experiments.judge.team_evaluate import evaluate_team_table, write_team_evaluation
    from learning.qtable import load_qtable

    common.check_team_kinematic(args, "evaluates")
    table = load_qtable(args.qtable)
    out = args.out or Path(f"runs/evaluate-kinematic-{args.guard}-{args.teams}")
    check_evaluation_out(out, args.force)
    records = evaluate_team_table(table, args.teams, args.guard, args.games, args.seed)
    summary = write_team_evaluation(records, out, args.teams, args.guard, args.seed)
    summary["qtable"] = str(args.qtable)
    if args.json:
        common.print_json(summary)
    else:
        print(
            f"{args.teams}: {args.games} games of the shared table vs the {args.guard} guard "
            f"team: team payoff {summary['mean']:.3f} +- {summary['std']:.3f}, "
            f"{summary['reached_mean']:.2f} reached per game (pairwise-NE team "
            f"{summary['ne_payoff']:.3f}, {summary['ne_reached']} reached)"
        )
        print(f"wrote {out}/")
    return 0
