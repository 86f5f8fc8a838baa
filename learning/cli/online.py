"""``territory online``: learning across successive games, one session or replicates."""

from __future__ import annotations

import argparse
import math
import os
from pathlib import Path

from learning.cli import common, guards
from learning.cli.guards import LEARN_CHOICES

NAME = "online"
HELP = "learn online across successive games on the robots (paper 7.2)"
DESCRIPTION = (
    "A session of successive games in which the invader (the paper's FQL, or with --preset "
    "improved the actor-critic) learns during play and keeps its table from game to game, "
    "every game from invader (5, 5) vs "
    "guard (5, 25) with lab-like start jitter. Logs games.csv as it goes, keeps the "
    "current table in qtable.npz and checkpoints after every game; --resume continues an "
    "interrupted session exactly. --learn guard lets the guard learn instead, against a "
    "fixed --invader; --learn both lets both sides learn from the same games."
)


def add(p: argparse.ArgumentParser) -> None:
    """Declare the options of ``territory online`` on ``p``."""
    from sim.core.policies import FIXED_INVADERS, GUARDS

    p.add_argument(
        "--guard",
        choices=sorted(GUARDS),
        help="the fixed guard the invader learns against (required with --learn invader)",
    )
    p.add_argument(
        "--learn",
        choices=LEARN_CHOICES,
        default="invader",
        help="who learns: the invader (default), the guard against --invader, or both sides "
        "from the same games (docs/rules.md §7; 1v1 only)",
    )
    p.add_argument(
        "--invader",
        choices=sorted(FIXED_INVADERS),
        help="the fixed invader a learning guard plays against (--learn guard; default: ne)",
    )
    common.add_frame(p)
    p.add_argument(
        "--guard-qtable-init",
        type=Path,
        metavar="F",
        help="start a learning guard from this guard table (territory train --learn guard, or "
        "an earlier session's guard.npz) instead of fresh tables",
    )
    p.add_argument(
        "--br-seeds",
        type=common.non_negative_int,
        metavar="N",
        help="--learn both: best responses trained per side and start set for the final pair's "
        "exploitability, judged on the model once the session is complete (default: 3; 0 "
        "skips it)",
    )
    p.add_argument(
        "--judge-starts",
        metavar="LIST",
        help="--learn both: the start sets the exploitability is judged on, comma-separated "
        "from test, arena, contested (default: test,arena)",
    )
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
        "--learner",
        choices=["fql", "facl"],
        help="the learner with its default settings: fql is --preset paper, facl --preset "
        "improved (a learning guard: the guard presets of the same names)",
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
    """The :class:`~learning.experiments.online.config.SessionConfig` the arguments describe."""
    from learning.experiments.online.config import ONLINE_PRESETS, SessionConfig
    from learning.presets import GUARD_PRESETS, LEARNER_PRESETS

    physics = common.physics_params_from_args(args)
    _check_learn_args(args)
    init, digest = _warm_start(args, "qtable_init")
    guard_init, guard_digest = _warm_start(args, "guard_qtable_init")
    if guard_init is not None:
        _guard_table(guard_init)  # its role, before anything else is read from it
    chosen = args.preset
    if args.learner is not None:
        if chosen is not None and ONLINE_PRESETS[chosen]["learner"] != args.learner:
            raise common.UsageError(
                f"--learner {args.learner}: the {chosen} preset is the "
                f"{ONLINE_PRESETS[chosen]['learner']} learner (--preset "
                f"{LEARNER_PRESETS[args.learner]} is {args.learner}'s)"
            )
        chosen = LEARNER_PRESETS[args.learner]
    table = init or guard_init
    role = "invader" if init else "guard"
    preset = chosen or ("improved" if table and _table_learner(table, role) == "facl" else "paper")
    learner = dict(ONLINE_PRESETS[preset])
    fql = learner["learner"] == "fql"
    guard: dict = {}
    if args.learn != "invader":
        settings = GUARD_PRESETS[preset]()
        frame = args.frame or (_table_frame(guard_init) if guard_init else "relative")
        guard = {
            "learn": args.learn,
            "frame": frame,
            "guard_fql": settings.fql,
            "guard_facl": settings.facl,
            "guard_qtable_init": guard_init,
            "guard_qtable_init_sha256": guard_digest,
            **({"invader": args.invader} if args.invader is not None else {}),
        }
        if args.learn == "guard":  # the invader's settings are not used
            learner = {"learner": settings.learner}
    if not fql and args.schedule is not None:
        raise common.UsageError("--schedule: only for the paper (FQL) learner")
    schedule = args.schedule or (
        "finetune" if init and fql and args.learn == "invader" else "paper"
    )
    if schedule == "finetune" and init is None:
        raise common.UsageError(
            "--schedule: finetune refines a trained table; give --qtable-init FILE"
        )
    return SessionConfig(
        guard=args.guard or "optimal",
        backend=args.backend,
        games=args.games,
        seed=args.seed,
        schedule=schedule,
        qtable_init=init,
        qtable_init_sha256=digest,
        physics=physics,
        teams=args.teams,
        **learner,
        **guard,
    )


def _check_learn_args(args: argparse.Namespace) -> None:
    """Refuse, in one line, what ``--learn`` does not combine with."""
    for flag in ("br_seeds", "judge_starts"):
        if getattr(args, flag) is not None and args.learn != "both":
            raise common.UsageError(f"--{flag.replace('_', '-')}: only with --learn both")
    if args.learn == "invader":
        for flag in ("invader", "frame", "guard_qtable_init"):
            if getattr(args, flag) is not None:
                name = "--" + flag.replace("_", "-")
                raise common.UsageError(f"{name}: only with --learn guard or --learn both")
        if args.guard is None:
            raise common.UsageError("--guard: required with --learn invader (optimal, ...)")
        return
    learn = args.learn
    if args.teams != "1v1":
        raise common.UsageError(f"--learn: {learn} (a learning guard) only with --teams 1v1")
    if args.guard is not None:
        raise common.UsageError(f"--guard: not with --learn {learn} (the guard learns)")
    if learn == "both" and args.invader is not None:
        raise common.UsageError("--invader: only with --learn guard (both sides learn here)")
    if learn == "guard" and args.qtable_init is not None:
        raise common.UsageError(
            "--qtable-init: the invader does not learn with --learn guard "
            "(a guard's table: --guard-qtable-init)"
        )
    if args.reference_qtable is not None:
        raise common.UsageError("--reference-qtable: only with --learn invader")
    if args.schedule == "finetune":
        raise common.UsageError("--schedule: finetune only with --learn invader")


def _table_learner(path: str, role: str = "invader") -> str:
    from learning.qtable import load_qtable

    if role == "guard":
        return _guard_table(path).learner
    return load_qtable(path).learner


def _guard_table(path: str):
    """The ``--guard-qtable-init`` table; a one-line error if it is not a guard's table."""
    from learning.qtable import QTableError, load_qtable

    try:
        return load_qtable(path, role="guard")
    except QTableError as err:
        raise common.UsageError(f"--guard-qtable-init: {err}") from None


def _table_frame(path: str) -> str:
    return _guard_table(path).meta.get("frame", "relative")


def _out(args: argparse.Namespace) -> Path:
    if args.out:
        return args.out
    if args.learn == "guard":
        return Path(f"runs/online-{args.backend}-guard-vs-{args.invader or 'ne'}")
    if args.learn == "both":
        return Path(f"runs/online-{args.backend}-both")
    suffix = "" if args.teams == "1v1" else f"-{args.teams}"
    return Path(f"runs/online-{args.backend}-{args.guard}{suffix}")


def _check_team_args(args: argparse.Namespace) -> None:
    """Refuse what a team session cannot do yet, in one line, before anything runs."""
    from learning.experiments.online.session import physics_team_backend_class
    from sim.team.rules import TEAM_GUARDS
    from sim.util.validate import ConfigError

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


def _warm_start(args: argparse.Namespace, name: str) -> tuple[str | None, str | None]:
    """A warm-start table's path and sha256 (``None, None``: from zero, or to be read).

    ``name`` is ``qtable_init`` (the invader's) or ``guard_qtable_init`` (a learning guard's).
    A resumed session knows its table by the sha256 in its checkpoint: the option may be left
    out, or point at a copy elsewhere, once the original file has moved.
    """
    from learning.experiments.infra.checkpoint import file_sha256
    from learning.experiments.online.outputs import CHECKPOINT
    from learning.experiments.online.session import load_session_config

    given = str(getattr(args, name)) if getattr(args, name) else None
    out = _out(args)
    if not args.resume or args.replicates is not None or not (out / CHECKPOINT).is_file():
        return given, None
    stored = load_session_config(out)
    path, digest = getattr(stored, name), getattr(stored, f"{name}_sha256")
    if path is None:
        return given, None
    if given is None or file_sha256(given) == digest:
        return path, digest
    return given, None


def _run_online(args: argparse.Namespace) -> int:
    from learning.experiments.online.session import evaluate_qtable, run_session
    from learning.qtable import load_qtable

    common.check_backend_args(args)
    _check_learn_args(args)
    if args.teams != "1v1":
        _check_team_args(args)
    for flag in ("qtable_init", "guard_qtable_init"):
        path = getattr(args, flag)
        if path is not None and not path.is_file():
            name = "--" + flag.replace("_", "-")
            raise common.UsageError(f"{name}: no such file {str(path)!r}")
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
    if reference is not None and config.learn == "invader":
        level = float(evaluate_qtable(load_qtable(reference), config).mean())
    if args.replicates is not None:
        for flag in ("br_seeds", "judge_starts"):
            if getattr(args, flag) is not None:
                name = "--" + flag.replace("_", "-")
                raise common.UsageError(f"{name}: one session's (not with --replicates)")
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
    if config.learn == "both" and result.complete and args.br_seeds != 0:
        summary = _with_exploitability(args, result)
    if args.json:
        common.print_json(summary)
    else:
        print(_online_line(summary, config))
        print(f"wrote {out}/")
    return 0


def _run_replicates(args: argparse.Namespace, config, out: Path, level: float | None) -> int:
    from learning.experiments.online.replicates import run_replicates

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
        if config.learns_guard:
            print(
                f"{s['replicates']} online sessions, {_sides_words(config)} on the "
                f"{config.backend} backend ({_learner_words(config)}), {config.games} games "
                f"each: last {s['last_n']} payoffs {s['level_text']} (mean +- 95% interval over "
                f"the sessions; {_benchmark_words(config)} {s['ne_payoff']:.3f}); reached "
                f"{s['reached']} of {s['reached_of']} games"
            )
        else:
            print(
                f"{s['replicates']} online sessions vs the {config.guard} guard on the "
                f"{config.backend} backend ({_learner_words(config)}), {config.games} games "
                f"each: last {s['last_n']} payoffs {s['level_text']} (mean +- 95% interval over "
                f"the sessions; NE {s['ne_payoff']:.3f}); reached {s['reached']} of "
                f"{s['reached_of']} games, streaks at the end {streaks}"
            )
        print(f"wrote {out}/")
    return 0


def _with_exploitability(args: argparse.Namespace, result) -> dict:
    """The summary of a complete both-sides session with its final pair's exploitability.

    Written into ``summary.json`` atomically; each line of it is printed unless ``--json``.
    """
    from learning.experiments.judge.exploitability import session_exploitability
    from learning.experiments.online.outputs import SUMMARY
    from sim.util import atomic

    br = 3 if args.br_seeds is None else args.br_seeds
    ex = session_exploitability(result, br, guards.judge_sets(args), os.cpu_count() or 1)
    summary = {**result.summary, "exploitability": ex}
    atomic.write_json(result.out / SUMMARY, summary)
    if not args.json:
        for name in ("test", "arena", "contested"):
            if name in ex:
                e = ex[name]
                print(
                    f"exploitability on {name} ({e['n_starts']} start"
                    f"{'' if e['n_starts'] == 1 else 's'}, on the model): guard "
                    f"{e['guard']['mean']:.3f}, invader {e['invader']['mean']:.3f}, NashConv "
                    f"{e['nash_conv']['mean']:.3f} (responses: the co-learned opponent, every "
                    f"analytic strategy, {br} trained)"
                )
    return summary


def _online_line(summary: dict, config) -> str:
    if config.learns_guard:
        return (
            f"online session, {_sides_words(config)} on the {config.backend} backend, "
            f"{summary['games_played']} games ({_learner_words(config)}): last "
            f"{summary['last_n']} payoffs {summary['last_mean']:.3f} +- {summary['last_std']:.3f} "
            f"({_benchmark_words(config)} {summary['ne_payoff']:.3f}); reached "
            f"{summary['reached']}, {summary['reached_streak_at_end']} in a row at the end"
        )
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


def _sides_words(config) -> str:
    if config.learn == "guard":
        return f"the guard learning vs the {config.invader} invader (the guard maximises)"
    return "invader and guard both learning"


def _benchmark_words(config) -> str:
    if config.learn == "guard":
        return f"optimal guard vs {config.invader}"
    return "NE vs optimal guard"


def _learner_words(config) -> str:
    if config.learns_guard:
        who = "FQL" if config.learner == "fql" else "actor-critic"
        start = "fresh" if config.guard_qtable_init is None else "from a table"
        preset = "paper" if config.learner == "fql" else "improved"
        return f"{who}, the {preset} guard preset, {config.frame} frame, guard {start}"
    if config.learner == "fql":
        return f"FQL, {config.schedule} schedule"
    return "actor-critic, its online schedule"
