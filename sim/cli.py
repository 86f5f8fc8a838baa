"""``territory``: the command line. Thin: it parses, validates and calls library functions.

Every bad input ends in one line on stderr naming the argument and its allowed range, exit
code 2, no traceback, and nothing written.
"""

from __future__ import annotations

import os

# BLAS worker threads spin on idle cores and slow the compiled loops; nothing here needs them.
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import argparse
import importlib
import json
import math
import sys
import threading
from collections.abc import Sequence
from pathlib import Path

from sim import atomic
from sim.config import DEFAULT_GUARD_START, DEFAULT_INVADER_START, GameConfig
from sim.policies import FIXED_INVADERS, GUARDS, Pose
from sim.rules import check_starts
from sim.validate import ConfigError


class UsageError(Exception):
    """A bad command-line value; the message is the one line the user sees."""


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> None:  # type: ignore[override]
        # argparse prints the whole usage block; one line is easier to read and to grep.
        self.exit(2, f"{self.prog}: error: {message}\n")


def _point(text: str) -> tuple[float, float]:
    parts = text.split(",")
    if len(parts) != 2:
        raise argparse.ArgumentTypeError(f"expected X,Y (two numbers), got {text!r}")
    try:
        x, y = (float(v) for v in parts)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected X,Y (two numbers), got {text!r}") from None
    return x, y


def _finite(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"must be a finite number, got {text!r}")
    return value


def check_start(
    config: GameConfig, invader: tuple[float, float], guard: tuple[float, float]
) -> None:
    """Raise :class:`ConfigError` naming the flag unless both starts are legal under ``config``.

    The invader must start outside the territory; the guard anywhere in the arena (the
    territory included) more than the capture distance from the invader.
    """
    check_starts(config, invader, guard, names=("--invader-start", "--guard-start"))


def _print_json(obj: object) -> None:
    sys.stdout.write(json.dumps(obj, indent=2) + "\n")


def _non_negative(text: str) -> float:
    value = _finite(text)
    if value < 0.0:
        raise argparse.ArgumentTypeError(f"must be >= 0, got {value:g}")
    return value


def _friction(text: str) -> float:
    value = _finite(text)
    if not 0.0 <= value <= 10.0:
        raise argparse.ArgumentTypeError(f"friction coefficient must lie in [0, 10], got {value:g}")
    return value


def _latency(text: str) -> int:
    value = _non_negative_int(text)
    if value > 100:
        raise argparse.ArgumentTypeError(f"must lie in [0, 100] control periods, got {value}")
    return value


def _separation(text: str) -> float:
    value = _finite(text)
    if not 0.0 < value <= 10.0:
        raise argparse.ArgumentTypeError(f"must lie in (0, 10], got {value:g}")
    return value


def _add_backend_args(p: argparse.ArgumentParser, gui: bool = True) -> None:
    from sim.backends import BACKENDS

    g = p.add_argument_group("backend (the physics options apply to --backend physics)")
    g.add_argument(
        "--backend",
        choices=BACKENDS,
        default="kinematic",
        help="ideal unicycles or PyBullet Husky-like robots (default: kinematic)",
    )
    g.add_argument(
        "--drive",
        choices=["calibrated", "uncalibrated"],
        default="calibrated",
        help="wheel-separation multiplier: the calibrated default or 1.0",
    )
    g.add_argument(
        "--wheel-separation",
        type=_separation,
        metavar="S",
        help="wheel-separation multiplier, in (0, 10] (overrides --drive)",
    )
    g.add_argument(
        "--robot-contact",
        choices=["pass", "capture"],
        help="the chassis pass through each other and capture is the 2-unit centre rule "
        "(pass, the default), or they collide and a touch also counts as capture (capture)",
    )
    g.add_argument(
        "--friction",
        type=_friction,
        metavar="MU",
        help="floor friction coefficient, in [0, 10] (default: 0.8)",
    )
    g.add_argument(
        "--position-noise",
        type=_non_negative,
        metavar="M",
        help="tracker position noise, std [m] >= 0 (default: 0.001)",
    )
    g.add_argument(
        "--heading-noise",
        type=_non_negative,
        metavar="RAD",
        help="tracker heading noise, std [rad] >= 0 (default: 0.005)",
    )
    g.add_argument(
        "--latency",
        type=_latency,
        metavar="N",
        help="tracker latency in 10 ms control periods, in [0, 100] (default: 1)",
    )
    if gui:
        g.add_argument(
            "--gui",
            action="store_true",
            help="open the PyBullet window (needs a display; physics only)",
        )


def physics_params_from_args(args: argparse.Namespace):
    """The :class:`sim.physics.PhysicsParams` the backend options describe."""
    from dataclasses import replace

    from sim.physics import UNCALIBRATED_WHEEL_SEPARATION, PhysicsParams

    params = PhysicsParams()
    changes: dict = {}
    if args.wheel_separation is not None:
        changes["wheel_separation"] = args.wheel_separation
    elif args.drive == "uncalibrated":
        changes["wheel_separation"] = UNCALIBRATED_WHEEL_SEPARATION
    if args.friction is not None:
        changes["floor_friction"] = args.friction
    if args.robot_contact is not None:
        changes["robot_contact"] = args.robot_contact
    tracker = {
        name: getattr(args, name)
        for name in ("position_noise", "heading_noise", "latency")
        if getattr(args, name) is not None
    }
    if tracker:
        changes["tracker"] = replace(params.tracker, **tracker)
    return replace(params, **changes)


_PHYSICS_FLAGS = (
    "wheel_separation",
    "robot_contact",
    "friction",
    "position_noise",
    "heading_noise",
    "latency",
)


def _check_backend_args(args: argparse.Namespace) -> None:
    if args.backend != "physics":
        for name in _PHYSICS_FLAGS:
            if getattr(args, name) is not None:
                flag = "--" + name.replace("_", "-")
                raise UsageError(f"{flag}: only with --backend physics")
        if args.drive != "calibrated":
            raise UsageError("--drive: only with --backend physics")
    _check_gui(args)


def _check_gui(args: argparse.Namespace) -> None:
    if getattr(args, "gui", False):
        if args.backend != "physics":
            raise UsageError("--gui: only with --backend physics")
        if not os.environ.get("DISPLAY") and sys.platform.startswith("linux"):
            raise UsageError("--gui: needs a display, and DISPLAY is not set (run headless)")


# --------------------------------------------------------------------------- play


def _add_play(sub: argparse._SubParsersAction) -> None:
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
    p.add_argument(
        "--seed",
        type=_non_negative_int,
        default=0,
        metavar="S",
        help="seed of the FQL invader's random tie-breaking and of the physics world's start "
        "jitter and tracker noise (default: 0)",
    )
    p.add_argument(
        "--guard",
        choices=sorted(GUARDS),
        default="optimal",
        help="guard strategy (default: optimal)",
    )
    p.add_argument(
        "--invader-start",
        type=_point,
        default=DEFAULT_INVADER_START,
        metavar="X,Y",
        help="invader start [units] (default: 5,5)",
    )
    p.add_argument(
        "--guard-start",
        type=_point,
        default=DEFAULT_GUARD_START,
        metavar="X,Y",
        help="guard start [units] (default: 5,25)",
    )
    p.add_argument(
        "--invader-heading",
        type=_finite,
        default=0.0,
        metavar="RAD",
        help="invader start heading [rad] (default: 0)",
    )
    p.add_argument(
        "--guard-heading",
        type=_finite,
        default=0.0,
        metavar="RAD",
        help="guard start heading [rad] (default: 0)",
    )
    p.add_argument(
        "--out",
        type=Path,
        default=Path("runs/play"),
        metavar="DIR",
        help="output directory (default: runs/play)",
    )
    p.add_argument(
        "--record",
        type=Path,
        metavar="FILE.gif",
        help="also render a top-down animation of the game (headless)",
    )
    _add_backend_args(p)
    p.add_argument("--json", action="store_true", help="print the summary as one JSON object")
    p.set_defaults(handler=_run_play)


def _run_play(args: argparse.Namespace) -> int:
    import numpy as np

    from sim.backends import make_backend
    from sim.game import play_game
    from sim.plotting import plot_game
    from sim.policies import Guard

    config = GameConfig()
    check_start(config, args.invader_start, args.guard_start)
    _check_backend_args(args)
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
        _print_json(summary)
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


# --------------------------------------------------------------------------- train


def _int_at_least(low: int):
    what = "a positive integer" if low == 1 else f"an integer >= {low}"

    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected {what}, got {text!r}") from None
        if value < low:
            raise argparse.ArgumentTypeError(f"must be {what}, got {value}")
        return value

    return parse


_positive_int = _int_at_least(1)
_non_negative_int = _int_at_least(0)


def _decay(text: str) -> float:
    value = _finite(text)
    if not 0.0 < value <= 1.0:
        raise argparse.ArgumentTypeError(f"must lie in (0, 1], got {value:g}")
    return value


def _add_train(sub: argparse._SubParsersAction) -> None:
    from learning.study import PRESETS

    p = sub.add_parser(
        "train",
        help="run the train-test study (paper Algorithm 2)",
        description="Train FQL invaders from zero Q-tables: --runs independent simulations "
        "of --epochs (one training game from random starts, one greedy test game each). "
        "Writes run-NN/qtable.npz, test_payoffs.csv, summary.json and figures to --out.",
    )
    p.add_argument("--guard", choices=sorted(GUARDS), required=True, help="guard strategy")
    p.add_argument(
        "--preset",
        choices=sorted(PRESETS),
        default="paper",
        help="study settings (default: paper, the paper's)",
    )
    p.add_argument("--runs", type=_positive_int, help="independent simulations (default: 10)")
    p.add_argument("--epochs", type=_positive_int, help="epochs per simulation (default: 400)")
    p.add_argument("--seed", type=_non_negative_int, default=0, help="root seed (default: 0)")
    p.add_argument(
        "--defuzz",
        choices=["arithmetic", "circular"],
        help="defuzzification (default: the preset's)",
    )
    for name in ("alpha", "gamma", "epsilon"):
        p.add_argument(
            f"--{name}-decay",
            type=_decay,
            metavar="F",
            help=f"per-epoch decay of {name}, in (0, 1] (default: the preset's)",
        )
    p.add_argument(
        "--workers",
        type=_positive_int,
        help="threads, or processes on physics (default: all cores)",
    )
    _add_backend_args(p, gui=False)
    p.add_argument(
        "--out",
        type=Path,
        metavar="DIR",
        help="output directory (default: runs/train-GUARD-PRESET, -physics on the robots)",
    )
    p.add_argument(
        "--force", action="store_true", help="replace a different study already in --out"
    )
    p.add_argument("--json", action="store_true", help="print the summary as one JSON object")
    p.set_defaults(handler=_run_train)


def study_from_args(args: argparse.Namespace):
    """The StudyConfig the train arguments describe (preset plus overrides)."""
    from dataclasses import replace

    from learning.study import preset

    overrides = {"guard": args.guard, "seed": args.seed}
    for name in ("runs", "epochs", "defuzz"):
        if getattr(args, name) is not None:
            overrides[name] = getattr(args, name)
    if args.backend == "physics":
        overrides["backend"] = "physics"
        overrides["physics"] = physics_params_from_args(args)
    config = preset(args.preset, **overrides)
    decays = {
        f"{n}_decay": getattr(args, f"{n}_decay")
        for n in ("alpha", "gamma", "epsilon")
        if getattr(args, f"{n}_decay") is not None
    }
    if decays:
        schedule = replace(config.fql.schedule, **decays)
        config = replace(config, fql=replace(config.fql, schedule=schedule))
    return config


def _run_train(args: argparse.Namespace) -> int:
    from learning.outputs import prepare_study_dir, write_study
    from learning.study import run_study

    _check_backend_args(args)
    config = study_from_args(args)
    suffix = "-physics" if config.backend == "physics" else ""
    out = args.out or Path(f"runs/train-{config.guard}-{config.preset}{suffix}")
    prepare_study_dir(out, config, args.force)
    # Matplotlib loads while the simulations run (they release the GIL): off the critical path.
    threading.Thread(target=importlib.import_module, args=("sim.plotting",), daemon=True).start()
    with _progress(total=config.runs * config.epochs, unit="epoch", desc="train") as bar:
        result = run_study(config, workers=args.workers, progress=bar.to)
    summary = write_study(result, out)
    if args.json:
        _print_json(summary)
    else:
        _print_train_summary(summary)
    return 0


def _print_train_summary(s: dict) -> None:
    print(
        f"FQL vs {s['guard']} guard ({s['preset']}, {s['defuzz']}, {s['backend']}), "
        f"{s['runs']} runs x {s['epochs']} epochs in {s['wall_s']:.2f} s"
    )
    print(
        f"  final test payoff : {s['mean']:.3f} +- {s['std']:.3f} (NE invader {s['ne_payoff']:.3f})"
    )
    print(f"  runs reaching     : {s['runs_reaching']} / {s['runs']}")
    r = s["reach_test"]
    print(f"  reach test (7,7)  : {r['reached']} / {r['of']} reached vs the optimal guard")
    print(f"  wrote {Path(s['files']['curves']).parent}/")


class _progress:
    """A tqdm bar on a terminal, silence otherwise; ``to(done, total)`` moves it."""

    def __init__(self, total: int, unit: str, desc: str) -> None:
        from tqdm import tqdm

        # No monitor thread: a process with one thread may fork its workers (learning.pool).
        tqdm.monitor_interval = 0
        self._bar = tqdm(
            total=total, unit=unit, desc=desc, disable=not sys.stderr.isatty(), leave=False
        )

    def to(self, done: int, total: int) -> None:
        self._bar.update(done - self._bar.n)

    def postfix(self, text: str) -> None:
        self._bar.set_postfix_str(text, refresh=False)

    def __enter__(self) -> _progress:
        return self

    def __exit__(self, *exc: object) -> None:
        self._bar.close()


# --------------------------------------------------------------------------- evaluate


def _add_evaluate(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "evaluate",
        help="play a Q-table greedily for several games (sim-to-real test)",
        description="Play a trained Q-table without learning for --games games from invader "
        "(5, 5) vs guard (5, 25) on the chosen backend (paper 7.1); write games.csv, "
        "trajectories.png (all games overlaid) and summary.json to --out.",
    )
    p.add_argument("--qtable", type=Path, required=True, metavar="FILE", help="Q-table (.npz)")
    p.add_argument("--guard", choices=sorted(GUARDS), required=True, help="guard strategy")
    p.add_argument("--games", type=_positive_int, default=10, help="games (default: 10)")
    p.add_argument("--seed", type=_non_negative_int, default=0, help="root seed (default: 0)")
    p.add_argument(
        "--out",
        type=Path,
        metavar="DIR",
        help="output directory (default: runs/evaluate-BACKEND-GUARD)",
    )
    p.add_argument(
        "--workers",
        type=_positive_int,
        metavar="N",
        help="processes the games are shared out over (default: all cores; the games are "
        "the same whatever the number)",
    )
    _add_backend_args(p, gui=False)
    p.add_argument("--json", action="store_true", help="print the summary as one JSON object")
    p.set_defaults(handler=_run_evaluate)


def _run_evaluate(args: argparse.Namespace) -> int:
    from learning.evaluate import evaluate_table, write_evaluation
    from learning.qtable import load_qtable

    _check_backend_args(args)
    table = load_qtable(args.qtable)
    params = physics_params_from_args(args) if args.backend == "physics" else None
    out = args.out or Path(f"runs/evaluate-{args.backend}-{args.guard}")
    with _progress(total=args.games, unit="game", desc="evaluate") as bar:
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
        _print_json(summary)
    else:
        print(
            f"{args.games} games on the {args.backend} backend vs the {args.guard} guard: "
            f"payoff {summary['mean']:.3f} +- {summary['std']:.3f}, "
            f"{summary['reached']} reached"
        )
        print(f"wrote {out}/")
    return 0


# --------------------------------------------------------------------------- online


def _add_online(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "online",
        help="learn online across successive games on the robots (paper 7.2)",
        description="A session of successive games in which the FQL invader learns during "
        "play and keeps its Q-table from game to game, every game from invader (5, 5) vs "
        "guard (5, 25) with lab-like start jitter. Logs games.csv as it goes, keeps the "
        "current table in qtable.npz and checkpoints after every game; --resume continues an "
        "interrupted session exactly.",
    )
    p.add_argument("--guard", choices=sorted(GUARDS), required=True, help="guard strategy")
    p.add_argument("--games", type=_positive_int, default=100, help="games (default: 100)")
    p.add_argument(
        "--qtable-init",
        type=Path,
        metavar="F",
        help="start from this Q-table (warm start) instead of a zero table",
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
        type=_int_at_least(1),
        metavar="N",
        help="play N independent sessions (seeds spawned from --seed), each in --out/session-NN, "
        "and aggregate them: level with its 95%% interval, reach counts, one figure",
    )
    p.add_argument(
        "--workers",
        type=_positive_int,
        metavar="N",
        help="processes the replicate sessions run on (default: all cores)",
    )
    p.add_argument("--seed", type=_non_negative_int, default=0, help="root seed (default: 0)")
    p.add_argument(
        "--out",
        type=Path,
        metavar="DIR",
        help="output directory (default: runs/online-BACKEND-GUARD)",
    )
    p.add_argument(
        "--resume",
        action="store_true",
        help="continue the interrupted session (or every unfinished replicate) in --out "
        "(same settings)",
    )
    _add_backend_args(p, gui=False)
    p.set_defaults(backend="physics")
    p.add_argument("--json", action="store_true", help="print the summary as one JSON object")
    p.set_defaults(handler=_run_online)


def session_from_args(args: argparse.Namespace):
    """The :class:`learning.online.SessionConfig` the online arguments describe."""
    from learning.online import SessionConfig

    physics = physics_params_from_args(args)
    schedule = args.schedule or ("finetune" if args.qtable_init else "paper")
    if schedule == "finetune" and args.qtable_init is None:
        raise UsageError("--schedule: finetune refines a trained table; give --qtable-init FILE")
    return SessionConfig(
        guard=args.guard,
        backend=args.backend,
        games=args.games,
        seed=args.seed,
        schedule=schedule,
        qtable_init=str(args.qtable_init) if args.qtable_init else None,
        physics=physics,
    )


def _run_online(args: argparse.Namespace) -> int:
    from learning.online import evaluate_qtable, run_session
    from learning.qtable import load_qtable

    _check_backend_args(args)
    if args.qtable_init is not None and not args.qtable_init.is_file():
        raise UsageError(f"--qtable-init: no such file {str(args.qtable_init)!r}")
    if args.workers is not None and args.replicates is None:
        raise UsageError("--workers: only with --replicates")
    config = session_from_args(args)
    out = args.out or Path(f"runs/online-{config.backend}-{config.guard}")
    reference = args.reference_qtable or args.qtable_init
    level = None
    if reference is not None:
        level = float(evaluate_qtable(load_qtable(reference), config).mean())
    if args.replicates is not None:
        return _run_replicates(args, config, out, level)
    with _progress(total=config.games, unit="game", desc="online") as bar:

        def progress(done: int, total: int, running: float) -> None:
            bar.to(done, total)
            if done and not math.isnan(running):
                bar.postfix(f"payoff(last 20) {running:.3f}")

        result = run_session(
            config, out, resume=args.resume, progress=progress, reference_level=level
        )
    summary = result.summary
    if args.json:
        _print_json(summary)
    else:
        print(_online_line(summary, config))
        print(f"wrote {out}/")
    return 0


def _run_replicates(args: argparse.Namespace, config, out: Path, level: float | None) -> int:
    from learning.replicates import run_replicates

    total = config.games * args.replicates
    with _progress(total=total, unit="game", desc=f"online x{args.replicates}") as bar:
        result = run_replicates(
            config,
            args.replicates,
            out,
            resume=args.resume,
            workers=args.workers,
            progress=bar.to,
            reference_level=level,
        )
    s = result.summary
    if args.json:
        _print_json(s)
    else:
        streaks = ", ".join(str(v) for v in s["reached_streaks_at_end"])
        print(
            f"{s['replicates']} online sessions vs the {config.guard} guard on the "
            f"{config.backend} backend ({config.schedule} schedule), {config.games} games each: "
            f"last {s['last_n']} payoffs {s['level_text']} (mean +- 95% interval over the "
            f"sessions; NE {s['ne_payoff']:.3f}); reached {s['reached']} of {s['reached_of']} "
            f"games, streaks at the end {streaks}"
        )
        print(f"wrote {out}/")
    return 0


def _online_line(summary: dict, config) -> str:
    return (
        f"online session vs the {config.guard} guard on the {config.backend} backend, "
        f"{summary['games_played']} games ({config.schedule} schedule): last "
        f"{summary['last_n']} payoffs "
        f"{summary['last_mean']:.3f} +- {summary['last_std']:.3f} (NE {summary['ne_payoff']:.3f}); "
        f"reached {summary['reached']}, {summary['reached_streak_at_end']} in a row at the end"
    )


# --------------------------------------------------------------------------- reproduce


def _add_reproduce(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "reproduce",
        help="reproduce the whole paper and write report.md / report.json",
        description="The kinematic train-test study for both guards, the reach test, the "
        "sim-to-real evaluation on the physics robots and the online sessions; writes "
        "report.md (every table and figure) and report.json to --out and prints the "
        "headline table. Re-running continues an interrupted reproduction.",
    )
    p.add_argument(
        "--quick", action="store_true", help="a reduced version for a first look (about a minute)"
    )
    p.add_argument("--seed", type=_non_negative_int, default=0, help="root seed (default: 0)")
    p.add_argument(
        "--out",
        type=Path,
        metavar="DIR",
        help="output directory (default: runs/reproduce or runs/reproduce-quick)",
    )
    p.add_argument(
        "--workers",
        type=_positive_int,
        metavar="N",
        help="processes the evaluations and online sessions share (default: all cores)",
    )
    p.add_argument("--json", action="store_true", help="print report.json's content")
    p.set_defaults(handler=_run_reproduce)


def _run_reproduce(args: argparse.Namespace) -> int:
    from learning.reproduce import headline_text, run_reproduce

    out = args.out or Path("runs/reproduce-quick" if args.quick else "runs/reproduce")
    report = run_reproduce(out, quick=args.quick, seed=args.seed, workers=args.workers)
    if args.json:
        _print_json(report)
    else:
        print(headline_text(report))
        print(f"\nwrote {out}/report.md ({report['wall_s']:.0f} s)")
    return 0


# --------------------------------------------------------------------------- study


def _add_study(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "study",
        help="run a study file: sweeps over traction, tracker noise, latency, drive, ...",
        description="Run every cell of a TOML study file (a base configuration, axes to "
        "sweep, frozen-table and/or online measurements; see learning/sweep.py) and write "
        "results.csv (one row per game), cells.csv and summary.json (mean, std, 95% "
        "bootstrap interval per cell) and the figures to --out. Each finished cell is "
        "stored at once; --resume runs only the unfinished ones.",
    )
    p.add_argument("file", type=Path, metavar="FILE.toml", help="the study file")
    p.add_argument(
        "--executor",
        choices=["process", "ray"],
        default="process",
        help="a local process pool (default) or Ray (pip install .[cluster])",
    )
    p.add_argument(
        "--workers",
        type=_positive_int,
        metavar="N",
        help="processes or Ray CPUs (default: all cores)",
    )
    p.add_argument(
        "--address",
        metavar="ADDR",
        help="Ray cluster to connect to, e.g. HOST:6379 (default: start a local one)",
    )
    p.add_argument(
        "--out", type=Path, metavar="DIR", help="output directory (default: runs/study-NAME)"
    )
    p.add_argument(
        "--resume",
        action="store_true",
        help="continue the interrupted study in --out: only unfinished cells run",
    )
    p.add_argument("--json", action="store_true", help="print the summary as one JSON object")
    p.set_defaults(handler=_run_study_file)


def _run_study_file(args: argparse.Namespace) -> int:
    import time

    from learning.sweep import load_study
    from learning.sweep_outputs import headline_lines
    from learning.sweep_run import ExecutorError, check_executor, run_sweep

    if args.address is not None and args.executor != "ray":
        raise UsageError("--address: only with --executor ray")
    try:
        check_executor(args.executor, args.address)
    except ConfigError as err:
        raise UsageError(f"--executor: {err}") from None
    spec = load_study(args.file)
    out = args.out or Path(f"runs/study-{spec.name}")
    start = time.perf_counter()
    with _progress(total=len(spec.cells), unit="cell", desc=f"study {spec.name}") as bar:
        try:
            result = run_sweep(
                spec,
                out,
                executor=args.executor,
                workers=args.workers,
                address=args.address,
                resume=args.resume,
                progress=bar.to,
            )
        except ExecutorError as err:
            sys.stderr.write(f"territory study: error: {err}\n")
            return 1
    s = result.summary
    if args.json:
        _print_json(s)
    else:
        print(
            f"study {s['study']}: {s['finished']} of {s['cells']} cells finished "
            f"({len(result.ran)} run now, {len(result.reused)} reused), {s['games']} games, "
            f"{time.perf_counter() - start:.1f} s on the {s['timing']['executor']} executor"
        )
        print("\n".join(headline_lines(s)))
        print(f"wrote {out}/")
    for failure in s["failures"]:
        sys.stderr.write(f"territory study: failed: {failure['error']}\n")
    return 1 if s["failures"] else 0


# --------------------------------------------------------------------------- main


def build_parser() -> argparse.ArgumentParser:
    """The ``territory`` argument parser with all subcommands."""
    parser = _Parser(
        prog="territory",
        description="Guarding a territory: a fuzzy Q-learning invader against a faster guard.",
    )
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)
    _add_play(sub)
    _add_train(sub)
    _add_evaluate(sub)
    _add_online(sub)
    _add_reproduce(sub)
    _add_study(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``territory`` console script; returns the exit code."""
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.handler(args))
    except (UsageError, ConfigError) as err:
        sys.stderr.write(f"territory {args.command}: error: {err}\n")
        return 2
    except KeyboardInterrupt:
        sys.stderr.write(f"territory {args.command}: interrupted\n")
        return 130


if __name__ == "__main__":
    sys.exit(main())
