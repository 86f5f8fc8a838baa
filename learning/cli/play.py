"""``territory play``: one game, its record, its figure and optionally a GIF."""

from __future__ import annotations

import argparse
from pathlib import Path

from learning.cli import common, guards
from sim.core.config import DEFAULT_GUARD_START, DEFAULT_INVADER_START, GameConfig
from sim.core.policies import FIXED_INVADERS, Pose
from sim.util import atomic

NAME = "play"
HELP = "play one game and write its record and plot"
DESCRIPTION = (
    "Play one game (or, with --teams NvM, one team game) on the kinematic model or the "
    "physics robots; write game.csv, trajectory.png and summary.json to --out."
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
    p.add_argument(
        "--qtable",
        type=Path,
        metavar="FILE",
        help="table (.npz) for --invader fql, or a deep RL network (.zip) train_sb3.py saved",
    )
    common.add_seed(
        p,
        "seed of the FQL invader's random tie-breaking and of the physics world's start "
        "jitter and tracker noise (default: 0)",
    )
    common.add_guard(p, default="optimal", table=True)
    p.add_argument(
        "--teams",
        default="1v1",
        metavar="NvM",
        help="N invaders against M guards, 1 <= N, M <= 8, on either backend "
        "(docs/rules.md §6; default: 1v1, the two-player game); --invader ne is the pairwise-NE "
        "benchmark team, --guard optimal the assignment guards, irrational the nearest chase",
    )
    for role, start in (("invader", DEFAULT_INVADER_START), ("guard", DEFAULT_GUARD_START)):
        x, y = start
        p.add_argument(
            f"--{role}-start",
            type=common.pose,
            action="append",
            metavar="X,Y[,PHI]",
            help=f"{role} start [units, rad] (default: {x:g},{y:g}); with --teams NvM, give "
            f"it once per {role} (default: the starts of docs/rules.md §6)",
        )
        p.add_argument(
            f"--{role}-heading",
            type=common.finite,
            metavar="RAD",
            help=f"{role} start heading [rad] (default: 0; 1v1 only)",
        )
    common.add_out(p, "runs/play", Path("runs/play"))
    p.add_argument(
        "--record",
        type=Path,
        metavar="FILE.gif",
        help="also render a top-down animation of the game (headless)",
    )
    p.add_argument(
        "--no-plot",
        action="store_true",
        help="write no trajectory.png (the game and summary only; faster)",
    )
    common.add_backend_args(p)
    common.add_json(p)
    p.set_defaults(handler=_run_play)


def _run_play(args: argparse.Namespace) -> int:
    import numpy as np

    from learning.experiments.infra.outdir import PLAY, claim
    from sim.core.game import play_game
    from sim.registry import make_backend

    config = GameConfig()
    teams = _teams(args)
    if teams != (1, 1):
        return _run_team_play(args, config, teams)
    invader_start = _single_start(args, "invader", DEFAULT_INVADER_START)
    guard_start = _single_start(args, "guard", DEFAULT_GUARD_START)
    common.check_start(config, invader_start[:2], guard_start[:2])
    common.check_backend_args(args)
    _check_record(args)
    claim(args.out, PLAY)
    invader = _make_invader(args, config)
    guard_rng = np.random.default_rng(np.random.SeedSequence(args.seed).spawn(3)[2])
    # One game: plain Python plays it in less time than numba takes to load.
    guard = guards.guard_policy(args, config, guard_rng, compiled=False)
    params = common.physics_params_from_args(args) if args.backend == "physics" else None
    world_rng = np.random.Generator(np.random.PCG64(np.random.SeedSequence(args.seed).spawn(2)[1]))
    backend = make_backend(args.backend, config, rng=world_rng, params=params, gui=args.gui)
    try:
        record = play_game(backend, invader, guard, invader_start, guard_start)
    finally:
        backend.close()
    files = _files(args)
    summary = {
        **record.summary(),
        "invader": args.invader,
        "qtable": str(args.qtable) if args.qtable else None,
        "guard": args.guard,
        "guard_qtable": str(args.guard_qtable) if args.guard_qtable else None,
        "backend": args.backend,
        "invader_start": list(invader_start),
        "guard_start": list(guard_start),
        "files": files,
    }
    title = f"{args.invader} invader vs {args.guard} guard"
    _write_played(args, record, summary, config, params, "plot_game", title)
    if args.json:
        common.print_json(summary)
    else:
        print(
            f"{record.outcome} after {record.duration_s:.2f} s ({record.steps} steps): "
            f"payoff {record.payoff:.4f} units"
        )
        print(f"wrote {_written(files)}")
    return 0


def _check_record(args: argparse.Namespace) -> None:
    """``--record``: a ``.gif`` name in a writable directory, or absent."""
    if args.record is not None and args.record.suffix.lower() != ".gif":
        raise common.UsageError(f"--record: expected a .gif file name, got {str(args.record)!r}")
    if args.record is not None:
        common.check_writable("--record", args.record.parent)


def _files(args: argparse.Namespace) -> dict[str, str]:
    """The files a played game writes (no figure with ``--no-plot``), by role."""
    out: Path = args.out
    files = {"record": str(out / "game.csv")}
    if not args.no_plot:
        files["plot"] = str(out / "trajectory.png")
    files["summary"] = str(out / "summary.json")
    if args.record is not None:
        files["animation"] = str(args.record)
    return files


def _write_played(args, record, summary: dict, config, params, plot: str, title: str) -> None:
    """Write a played game's files into ``args.out`` together.

    Its record, the figure drawn by ``sim.plotting.<plot>`` (not with ``--no-plot``), the GIF
    (``--record``), the marker and the summary.
    """
    from learning.experiments.infra.outdir import PLAY

    with atomic.staged_dir(args.out) as stage:
        record.to_csv(stage / "game.csv")
        if not args.no_plot:
            from sim import plotting  # matplotlib: only when a figure is drawn

            getattr(plotting, plot)(record, config, stage / "trajectory.png", title=title)
        if args.record is not None:
            from sim.physics.view import record_gif

            record_gif(record, args.record, config, params)
        atomic.write_json(stage / PLAY, {"kind": "play", **summary})
        atomic.write_json(stage / "summary.json", summary)


def _written(files: dict[str, str]) -> str:
    """The game's record, figure and summary, as ``play`` reports them."""
    return ", ".join(files[k] for k in ("record", "plot", "summary") if k in files)


def _make_invader(args: argparse.Namespace, config: GameConfig):
    from sim.core.policies import FixedInvader

    if args.invader != "fql":
        if args.qtable is not None:
            raise common.UsageError("--qtable: only used with --invader fql")
        return FixedInvader(config, args.invader, compiled=False)
    if args.qtable is None:
        raise common.UsageError(
            "--qtable: required with --invader fql (a .npz file from territory train)"
        )
    import numpy as np

    from learning.qtable import load_qtable

    if args.qtable.suffix == ".zip":
        from learning.deep_policy import load_deep_policy

        return load_deep_policy(args.qtable, "--qtable").greedy_invader(config)
    # Tie-breaking draws from default_rng(seed), exactly as the study's reach test does.
    # One game: plain Python plays it in less time than numba takes to load (same numbers).
    table = load_qtable(args.qtable)
    return table.greedy_invader(config, np.random.default_rng(args.seed), compiled=False)


def _teams(args: argparse.Namespace) -> tuple[int, int]:
    from sim.team.rules import parse_teams
    from sim.util.validate import ConfigError

    try:
        return parse_teams(args.teams)
    except ConfigError as err:
        raise common.UsageError(f"--{err}") from None


def _single_start(args: argparse.Namespace, role: str, default: tuple[float, float]) -> Pose:
    """The one start of ``role`` in a 1v1 game: ``--ROLE-start`` and ``--ROLE-heading``."""
    starts = getattr(args, f"{role}_start") or [default]
    if len(starts) > 1:
        raise common.UsageError(
            f"--{role}-start: given {len(starts)} times; 1v1 takes one (more need --teams NvM)"
        )
    start = starts[0]
    heading = getattr(args, f"{role}_heading")
    if len(start) == 3 and heading is not None:
        raise common.UsageError(
            f"--{role}-heading: the start {','.join(f'{v:g}' for v in start)} already gives "
            "a heading"
        )
    phi = start[2] if len(start) == 3 else (heading if heading is not None else 0.0)
    return Pose(start[0], start[1], phi)


def _run_team_play(args: argparse.Namespace, config: GameConfig, teams: tuple[int, int]) -> int:
    """``territory play --teams NvM``: one team game on either backend (docs/rules.md §6)."""
    import numpy as np

    from learning.experiments.infra.outdir import PLAY, claim
    from sim.registry import make_team_backend
    from sim.team.game import play_team_game
    from sim.team.rules import TeamConfig, check_team_starts

    shape = args.teams
    common.check_backend_args(args)
    from sim.team.rules import TEAM_GUARDS, TEAM_INVADERS

    if args.invader not in TEAM_INVADERS:
        raise common.UsageError(
            f"--invader: --teams {shape} takes one of {', '.join(TEAM_INVADERS)}, "
            f"got {args.invader!r}"
        )
    if args.guard not in TEAM_GUARDS:
        raise common.UsageError(
            f"--guard: --teams {shape} takes one of {', '.join(TEAM_GUARDS)}, got {args.guard!r}"
        )
    for flag, value in (
        ("--qtable", args.qtable),
        ("--invader-heading", args.invader_heading),
        ("--guard-heading", args.guard_heading),
    ):
        if value is not None:
            hint = " (give headings as X,Y,PHI in the starts)" if "heading" in flag else ""
            raise common.UsageError(f"{flag}: only with 1v1 teams{hint}")
    invaders, guards = check_team_starts(
        config,
        shape,
        args.invader_start,
        args.guard_start,
        names=("--invader-start", "--guard-start"),
    )
    team = TeamConfig(shape, invaders, guards, config)
    _check_record(args)
    claim(args.out, PLAY)
    params = common.physics_params_from_args(args) if args.backend == "physics" else None
    if args.backend == "kinematic":
        record = play_team_game(team, args.invader, args.guard)
    else:
        # The world's generator of the two-player play, from the same seed.
        seed = np.random.SeedSequence(args.seed).spawn(2)[1]
        backend = make_team_backend(
            args.backend,
            config,
            teams,
            rng=np.random.Generator(np.random.PCG64(seed)),
            params=params,
            gui=args.gui,
        )
        try:
            record = play_team_game(team, args.invader, args.guard, backend=backend)
        finally:
            backend.close()
    files = _files(args)
    summary = {
        **record.summary(),
        "teams": shape,
        "invader": args.invader,
        "guard": args.guard,
        "backend": args.backend,
        "invader_starts": [list(p) for p in team.invader_starts],
        "guard_starts": [list(p) for p in team.guard_starts],
        "note": "ne / ne-r invaders: pairwise-NE benchmarks (from P* / M*), not a proven "
        "equilibrium of the team game",
        "files": files,
    }
    title = f"{shape}: {args.invader} invaders vs {args.guard} guards ({args.backend})"
    _write_played(args, record, summary, config, params, "plot_team_game", title)
    if args.json:
        common.print_json(summary)
    else:
        print(
            f"{shape} after {record.duration_s:.2f} s ({record.steps} steps): team payoff "
            f"{record.team_payoff:.4f} units, {record.reached} / {record.n_invaders} reached"
        )
        for k, (o, v, n) in enumerate(
            zip(record.outcomes, record.payoffs, record.invader_steps, strict=True)
        ):
            print(f"  invader {k}: {o} after {n} steps, payoff {v:.4f} units")
        print(f"wrote {_written(files)}")
    return 0
