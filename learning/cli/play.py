"""``territory play``: one game, its record, its figure and optionally a GIF."""

from __future__ import annotations

import argparse
from pathlib import Path

from learning.cli import common
from sim import atomic
from sim.config import DEFAULT_GUARD_START, DEFAULT_INVADER_START, GameConfig
from sim.policies import FIXED_INVADERS, Pose

NAME = "play"
HELP = "play one game and write its record and plot"
DESCRIPTION = (
    "Play one game on the kinematic model; write game.csv, trajectory.png "
    "and summary.json to --out."
)


def add(p: argparse.ArgumentParser) -> None:
    """Declare the options of ``territory play`` on ``p``."""
    p.add_argument(
        "--invader",
        choices=[*sorted(FIXED_INVADERS), "fql"],
        default="ne",
        help="invader strategy (default: ne, the Nash-equilibrium benchmark); fql plays a "
        "Q-table greedily (needs --qtable)",
    )
    p.add_argument("--qtable", type=Path, metavar="FILE", help="Q-table (.npz) for --invader fql")
    common.add_seed(
        p,
        "seed of the FQL invader's random tie-breaking and of the physics world's start "
        "jitter and tracker noise (default: 0)",
    )
    common.add_guard(p, default="optimal")
    for role, start in (("invader", DEFAULT_INVADER_START), ("guard", DEFAULT_GUARD_START)):
        x, y = start
        p.add_argument(
            f"--{role}-start",
            type=common.point,
            default=start,
            metavar="X,Y",
            help=f"{role} start [units] (default: {x:g},{y:g})",
        )
        p.add_argument(
            f"--{role}-heading",
            type=common.finite,
            default=0.0,
            metavar="RAD",
            help=f"{role} start heading [rad] (default: 0)",
        )
    common.add_out(p, "runs/play", Path("runs/play"))
    p.add_argument(
        "--record",
        type=Path,
        metavar="FILE.gif",
        help="also render a top-down animation of the game (headless)",
    )
    common.add_backend_args(p)
    common.add_json(p)
    p.set_defaults(handler=_run_play)


def _run_play(args: argparse.Namespace) -> int:
    import numpy as np

    from learning.experiments.outdir import PLAY, claim
    from sim.backends import make_backend
    from sim.game import play_game
    from sim.plotting import plot_game
    from sim.policies import Guard

    config = GameConfig()
    common.check_start(config, args.invader_start, args.guard_start)
    common.check_backend_args(args)
    if args.record is not None and args.record.suffix.lower() != ".gif":
        raise common.UsageError(f"--record: expected a .gif file name, got {str(args.record)!r}")
    if args.record is not None:
        common.check_writable("--record", args.record.parent)
    claim(args.out, PLAY)
    invader_start = Pose(*args.invader_start, args.invader_heading)
    guard_start = Pose(*args.guard_start, args.guard_heading)
    invader = _make_invader(args, config)
    params = common.physics_params_from_args(args) if args.backend == "physics" else None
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
    with atomic.staged_dir(out) as stage:
        record.to_csv(stage / "game.csv")
        title = f"{args.invader} invader vs {args.guard} guard"
        plot_game(record, config, stage / "trajectory.png", title=title)
        if args.record is not None:
            from sim.physics.view import record_gif

            record_gif(record, args.record, config, params)
        atomic.write_json(stage / PLAY, {"kind": "play", **summary})
        atomic.write_json(stage / "summary.json", summary)
    if args.json:
        common.print_json(summary)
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
            raise common.UsageError("--qtable: only used with --invader fql")
        return FixedInvader(config, args.invader)
    if args.qtable is None:
        raise common.UsageError(
            "--qtable: required with --invader fql (a .npz file from territory train)"
        )
    import numpy as np

    from learning.qtable import load_qtable

    # Tie-breaking draws from default_rng(seed), exactly as the study's reach test does.
    return load_qtable(args.qtable).greedy_invader(config, np.random.default_rng(args.seed))
