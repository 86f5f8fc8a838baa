"""``territory online``: learning across successive games, one session or replicates."""

from __future__ import annotations

import argparse
import math
from pathlib import Path

from learning.cli import common

NAME = "online"
HELP = "learn online across successive games on the robots (paper 7.2)"
DESCRIPTION = (
    "A session of successive games in which the invader (the paper's FQL, or with --preset "
    "improved the actor-critic) learns during play and keeps its table from game to game, "
    "every game from invader (5, 5) vs "
    "guard (5, 25) with lab-like start jitter. Logs games.csv as it goes, keeps the "
    "current table in qtable.npz and checkpoints after every game; --resume continues an "
    "interrupted session exactly."
)


def add(p: argparse.ArgumentParser) -> None:
    """Declare the options of ``territory online`` on ``p``."""
    common.add_guard(p)
    common.add_teams(
        p,
        "one table shared by all invaders, learning online from the team's default starts "
        "against the optimal, optimal-r or irrational guard team",
    )
    p.add_argument("--games", type=common.positive_int, default=100, help="games (default: 100)")
    p.add_argument(
        "--preset",
        choices=["paper", "improved"],
        help="the learner: paper, the paper's FQL and eq. (13) per game; improved, the "
        "actor-critic with its online schedule (default: paper, or the --qtable-init "
        "table's learner)",
    )
    p.add_argument(
        "--qtable-init",
        type=Path,
        metavar="F",
        help="start from this table (warm start, either learner's) instead of a fresh one",
    )
    p.add_argument(
        "--reference-qtable",
        type=Path,
        metavar="F",
        help="sim-trained table whose level on the same setup is drawn in the "
        "payoff figure (default: --qtable-init, if given)",
    )
    p.add_argument(
        "--schedule",
        choices=["paper", "finetune"],
        help="learning factors per game: paper, eq. (13) with the game as the epoch (default "
        "from a zero table); finetune, small steps without exploration for a trained table "
        "(default with --qtable-init)",
    )
    p.add_argument(
        "--replicates",
        type=common.int_at_least(1),
        metavar="N",
        help="play N independent sessions (seeds spawned from --seed), each in --out/session-NN, "
        "and aggregate them: level with its 95%% interval, reach counts, one figure",
    )
    common.add_executor_args(p, "replicate sessions")
    common.add_seed(p)
    common.add_out(p, "runs/online-BACKEND-GUARD")
    p.add_argument(
        "--resume",
        action="store_true",
        help="continue the interrupted session (or every unfinished replicate) in --out "
        "(same settings)",
    )
    common.add_backend_args(p, gui=False)
    p.set_defaults(backend="physics")
    common.add_json(p)
    p.set_defaults(handler=_run_online)


def session_from_args(args: argparse.Namespace):
    """The :class:`learning.experiments.online.SessionConfig` the online arguments describe."""
    from learning.experiments.session_config import ONLINE_PRESETS, SessionConfig

    physics = common.physics_params_from_args(args)
    init, digest = _warm_start(args)
    preset = args.preset or ("improved" if init and _table_learner(init) == "facl" else "paper")
    learner = ONLINE_PRESETS[preset]
    fql = learner["learner"] == "fql"
    if not fql and args.schedule is not None:
        raise common.UsageError("--schedule: only for the paper (FQL) learner")
    schedule = args.schedule or ("finetune" if init and fql else "paper")
    if schedule == "finetune" and init is None:
        raise common.UsageError(
            "--schedule: finetune refines a trained table; give --qtable-init FILE"
        )
    return SessionConfig(
        guard=args.guard,
        backend=args.backend,
        games=args.games,
        seed=args.seed,
        schedule=schedule,
        qtable_init=init,
        qtable_init_sha256=digest,
        physics=physics,
        teams=args.teams,
        **learner,
    )


def _table_learner(path: str) -> str:
    from learning.qtable import load_qtable

    return load_qtable(path).learner


def _out(args: argparse.Namespace) -> Path:
    suffix = "" if args.teams == "1v1" else f"-{args.teams}"
    return args.out or Path(f"runs/online-{args.backend}-{args.guard}{suffix}")


def _check_team_args(args: argparse.Namespace) -> None:
    """Refuse what a team session cannot do yet, in one line, before anything runs."""
    from learning.experiments.online import physics_team_backend_class
    from sim.team import TEAM_GUARDS
    from sim.validate import ConfigError

    if args.guard not in TEAM_GUARDS:
        raise common.UsageError(
            f"--guard: --teams {args.teams} takes one of {', '.join(TEAM_GUARDS)}, "
            f"got {args.guard!r}"
        )
    if args.replicates is not None:
        raise common.UsageError(f"--replicates: not with --teams {args.teams} (one session)")
    if args.backend == "physics":
        try:
            physics_team_backend_class()
        except ConfigError as err:
            raise common.UsageError(f"--{err}") from None


def _warm_start(args: argparse.Namespace) -> tuple[str | None, str | None]:
    """The warm-start table's path and sha256 (``None, None``: from zero, or to be read).

    A resumed session knows its table by the sha256 in its checkpoint: ``--qtable-init`` may
    be left out, or point at a copy elsewhere, once the original file has moved.
    """
    from learning.experiments.checkpoint import file_sha256
    from learning.experiments.online import load_session_config
    from learning.experiments.online_outputs import CHECKPOINT

    given = str(args.qtable_init) if args.qtable_init else None
    out = _out(args)
    if not args.resume or args.replicates is not None or not (out / CHECKPOINT).is_file():
        return given, None
    stored = load_session_config(out)
    if stored.qtable_init is None:
        return given, None
    if given is None or file_sha256(given) == stored.qtable_init_sha256:
        return stored.qtable_init, stored.qtable_init_sha256
    return given, None


def _run_online(args: argparse.Namespace) -> int:
    from learning.experiments.online import evaluate_qtable, run_session
    from learning.qtable import load_qtable

    common.check_backend_args(args)
    if args.teams != "1v1":
        _check_team_args(args)
    if args.qtable_init is not None and not args.qtable_init.is_file():
        raise common.UsageError(f"--qtable-init: no such file {str(args.qtable_init)!r}")
    if args.replicates is None:
        for name, given in (
            ("workers", args.workers is not None),
            ("address", args.address),
            ("executor", args.executor != "process"),
        ):
            if given:
                raise common.UsageError(f"--{name}: only with --replicates")
    common.check_executor_args(args)
    config = session_from_args(args)
    out = _out(args)
    reference = args.reference_qtable or args.qtable_init
    level = None
    if reference is not None:
        level = float(evaluate_qtable(load_qtable(reference), config).mean())
    if args.replicates is not None:
        return _run_replicates(args, config, out, level)
    with common.Progress(total=config.games, unit="game", desc="online") as bar:

        def progress(done: int, total: int, running: float) -> None:
            bar.to(done, total)
            if done and not math.isnan(running):
                bar.postfix(f"payoff(last 20) {running:.3f}")

        result = run_session(
            config, out, resume=args.resume, progress=progress, reference_level=level
        )
    summary = result.summary
    if args.json:
        common.print_json(summary)
    else:
        print(_online_line(summary, config))
        print(f"wrote {out}/")
    return 0


def _run_replicates(args: argparse.Namespace, config, out: Path, level: float | None) -> int:
    from learning.experiments.replicates import run_replicates

    total = config.games * args.replicates
    with common.Progress(total=total, unit="game", desc=f"online x{args.replicates}") as bar:
        result = run_replicates(
            config,
            args.replicates,
            out,
            resume=args.resume,
            progress=bar.to,
            reference_level=level,
            **common.executor_options(args),
        )
    s = result.summary
    if args.json:
        common.print_json(s)
    else:
        streaks = ", ".join(str(v) for v in s["reached_streaks_at_end"])
        print(
            f"{s['replicates']} online sessions vs the {config.guard} guard on the "
            f"{config.backend} backend ({_learner_words(config)}), {config.games} games each: "
            f"last {s['last_n']} payoffs {s['level_text']} (mean +- 95% interval over the "
            f"sessions; NE {s['ne_payoff']:.3f}); reached {s['reached']} of {s['reached_of']} "
            f"games, streaks at the end {streaks}"
        )
        print(f"wrote {out}/")
    return 0


def _online_line(summary: dict, config) -> str:
    if config.teams != "1v1":
        return (
            f"online {config.teams} team session (one shared table) vs the {config.guard} guard "
            f"team on the {config.backend} backend, {summary['games_played']} games "
            f"({_learner_words(config)}): last {summary['last_n']} team payoffs "
            f"{summary['last_mean']:.3f} +- {summary['last_std']:.3f} (pairwise-NE team "
            f"{summary['ne_payoff']:.3f}); {summary['reached_mean']:.2f} invaders reached per game"
        )
    return (
        f"online session vs the {config.guard} guard on the {config.backend} backend, "
        f"{summary['games_played']} games ({_learner_words(config)}): last "
        f"{summary['last_n']} payoffs "
        f"{summary['last_mean']:.3f} +- {summary['last_std']:.3f} (NE {summary['ne_payoff']:.3f}); "
        f"reached {summary['reached']}, {summary['reached_streak_at_end']} in a row at the end"
    )


def _learner_words(config) -> str:
    if config.learner == "fql":
        return f"FQL, {config.schedule} schedule"
    return "actor-critic, its online schedule"
