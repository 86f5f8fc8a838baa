"""``territory play``."""

from __future__ import annotations

import argparse
from pathlib import Path

from learning.cli.common import (
    UsageError,
    add_backend_args,
    add_guard,
    add_json,
    add_out,
    add_seed,
    check_backend_args,
    check_start,
    finite,
    physics_params_from_args,
    point,
    print_json,
)
from sim import atomic
from sim.config import DEFAULT_GUARD_START, DEFAULT_INVADER_START, GameConfig
from sim.policies import FIXED_INVADERS, Pose


def add(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "play",
        help="play one game and write its record and plot",
        description="Play one game on the kinematic model; write game.csv, trajectory.png "
        "and summary.json to --out.",
    )
    p.add_argument(
        "--invader",
        choices=[*sorted(FIXED_INVADERS), "fql"],
        default="ne",
        help="invader strategy (default: ne, the Nash-equilibrium benchmark); fql plays a "
        "Q-table greedily (needs --qtable)",
    )
    p.add_argument("--qtable", type=Path, metavar="FILE", help="Q-table (.npz) for --invader fql")
    add_seed(
        p,
        "seed of the FQL invader's random tie-breaking and of the physics world's start "
        "jitter and tracker noise (default: 0)",
    )
    add_guard(p, default="optimal")
    p.add_argument(
        "--invader-start",
        type=point,
        default=DEFAULT_INVADER_START,
        metavar="X,Y",
        help="invader start [units] (default: 5,5)",
    )
    p.add_argument(
        "--guard-start",
        type=point,
        default=DEFAULT_GUARD_START,
        metavar="X,Y",
        help="guard start [units] (default: 5,25)",
    )
    p.add_argument(
        "--invader-heading",
        type=finite,
        default=0.0,
        metavar="RAD",
        help="invader start heading [rad] (default: 0)",
    )
    p.add_argument(
        "--guard-heading",
        type=finite,
        default=0.0,
        metavar="RAD",
        help="guard start heading [rad] (default: 0)",
    )
    add_out(p, "runs/play", Path("runs/play"))
    p.add_argument(
        "--record",
        type=Path,
        metavar="FILE.gif",
        help="also render a top-down animation of the game (headless)",
    )
    add_backend_args(p)
    add_json(p)
    p.set_defaults(handler=_run_play)


def _run_play(args: argparse.Namespace) -> int:
    import numpy as np

    from sim.backends import make_backend
    from sim.game import play_game
    from sim.plotting import plot_game
    from sim.policies import Guard

    config = GameConfig()
    check_start(config, args.invader_start, args.guard_start)
    check_backend_args(args)
    if args.record is not None and args.record.suffix.lower() != ".gif":
        raise UsageError(f"--record: expected a .gif file name, got {str(args.record)!r}")
    invader_start = Pose(*args.invader_start, args.invader_heading)
    guard_start = Pose(*args.guard_start, args.guard_heading)
    invader = _make_invader(args, config)
    params = physics_params_from_args(args) if args.backend == "physics" else None
    world_rng = np.random.Generator(np.random.PCG64(np.random.SeedSequence(args.seed).spawn(2)[1]))
    backend = make_backend(args.backend, config, rng=world_rng, params=params, gui=args.gui)
    try:
        record = play_game(backend, invader, Guard(config, args.guard), invader_start, guard_start)
    finally:
        backend.close()
    out: Path = args.out
    files = {
        "record": str(out / "game.csv"),
        "plot": str(out / "trajectory.png"),
        "summary": str(out / "summary.json"),
    }
    if args.record is not None:
        files["animation"] = str(args.record)
    summary = {
        **record.summary(),
        "invader": args.invader,
        "qtable": str(args.qtable) if args.qtable else None,
        "guard": args.guard,
        "backend": args.backend,
        "invader_start": list(invader_start),
        "guard_start": list(guard_start),
        "files": files,
    }
    record.to_csv(files["record"])
    plot_game(record, config, files["plot"], title=f"{args.invader} invader vs {args.guard} guard")
    if args.record is not None:
        from sim.physics.view import record_gif

        record_gif(record, args.record, config, params)
    atomic.write_json(files["summary"], summary)
    if args.json:
        print_json(summary)
    else:
        print(
            f"{record.outcome} after {record.duration_s:.2f} s ({record.steps} steps): "
            f"payoff {record.payoff:.4f} units"
        )
        print(f"wrote {files['record']}, {files['plot']}, {files['summary']}")
    return 0


def _make_invader(args: argparse.Namespace, config: GameConfig):
    from sim.policies import FixedInvader

    if args.invader != "fql":
        if args.qtable is not None:
            raise UsageError("--qtable: only used with --invader fql")
        return FixedInvader(config, args.invader)
    if args.qtable is None:
        raise UsageError("--qtable: required with --invader fql (a .npz file from territory train)")
    import numpy as np

    from learning.qtable import load_qtable

    # Tie-breaking draws from default_rng(seed), exactly as the study's reach test does.
    return load_qtable(args.qtable).greedy_invader(config, np.random.default_rng(args.seed))
