"""``territory evaluate``."""

from __future__ import annotations

import argparse
import os
from pathlib import Path

from learning.cli.common import (
    Progress,
    add_backend_args,
    add_guard,
    add_json,
    add_out,
    add_seed,
    add_workers,
    check_backend_args,
    physics_params_from_args,
    positive_int,
    print_json,
)


def add(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "evaluate",
        help="play a Q-table greedily for several games (sim-to-real test)",
        description="Play a trained Q-table without learning for --games games from invader "
        "(5, 5) vs guard (5, 25) on the chosen backend (paper 7.1); write games.csv, "
        "trajectories.png (all games overlaid) and summary.json to --out.",
    )
    p.add_argument("--qtable", type=Path, required=True, metavar="FILE", help="Q-table (.npz)")
    add_guard(p)
    p.add_argument("--games", type=positive_int, default=10, help="games (default: 10)")
    add_seed(p)
    add_out(p, "runs/evaluate-BACKEND-GUARD")
    add_workers(
        p,
        "processes the games are shared out over (default: all cores; the games are "
        "the same whatever the number)",
    )
    add_backend_args(p, gui=False)
    add_json(p)
    p.set_defaults(handler=_run_evaluate)


def _run_evaluate(args: argparse.Namespace) -> int:
    from learning.experiments.evaluate import evaluate_table, write_evaluation
    from learning.qtable import load_qtable

    check_backend_args(args)
    table = load_qtable(args.qtable)
    params = physics_params_from_args(args) if args.backend == "physics" else None
    out = args.out or Path(f"runs/evaluate-{args.backend}-{args.guard}")
    with Progress(total=args.games, unit="game", desc="evaluate") as bar:
        evaluation = evaluate_table(
            table,
            args.guard,
            args.backend,
            args.games,
            args.seed,
            params,
            progress=bar.to,
            workers=args.workers or os.cpu_count() or 1,
        )
    summary = write_evaluation(evaluation, out)
    summary["qtable"] = str(args.qtable)
    if args.json:
        print_json(summary)
    else:
        print(
            f"{args.games} games on the {args.backend} backend vs the {args.guard} guard: "
            f"payoff {summary['mean']:.3f} +- {summary['std']:.3f}, "
            f"{summary['reached']} reached"
        )
        print(f"wrote {out}/")
    return 0
