"""What the subcommands share: the parser, the option types and checks, progress bars.

Option types turn a bad value into argparse's one-line error naming the flag; the checks
raise :class:`UsageError` for combinations no type can see (a physics option on the
kinematic backend).
"""

from __future__ import annotations

import argparse
import math
import os
import re
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any

from sim.core.config import GameConfig
from sim.core.rules import check_starts
from sim.envs.view import has_display
from sim.physics.params import FRICTION_RANGE, WHEEL_SEPARATION_RANGE
from sim.physics.tracker import (
    FILTERS,
    MAX_FILTER_ACCELERATION,
    MAX_FILTER_TURN_ACCELERATION,
    MAX_LATENCY,
)
from sim.util.limits import MAX_HEADING_NOISE, MAX_POSITION_NOISE
from sim.util.validate import ConfigError, closest, integer_error, number_error


class UsageError(Exception):
    """A bad command-line value; the message is the one line the user sees."""


class Parser(argparse.ArgumentParser):
    """An argument parser whose errors are one line and suggest the closest option or choice.

    ``territory play --seeed 3`` answers ``unrecognized arguments: --seeed 3 (did you mean
    --seed?)``, and a misspelled choice names the closest allowed one, with the same matcher
    as the study files' keys (:func:`sim.util.validate.closest`).
    """

    def error(self, message: str) -> None:  # type: ignore[override]
        # argparse prints the whole usage block; one line is easier to read and to grep.
        self.exit(2, f"{self.prog}: error: {self.suggest(message)}\n")

    def parse_args(self, args=None, namespace=None):  # type: ignore[override]
        # Unrecognized options are reported by the parser that knows the subcommand's options.
        parsed, extras = self.parse_known_args(args, namespace)
        if extras:
            parser = getattr(self, "commands", {}).get(getattr(parsed, "command", None), self)
            parser.error(f"unrecognized arguments: {' '.join(extras)}")
        return parsed

    def suggest(self, message: str) -> str:
        """``message`` with a "did you mean" for a misspelled option or choice, if one is close."""
        choice = re.match(
            r"argument (\S+): invalid choice: '([^']*)' \(choose from (.*)\)$", message
        )
        if choice:
            allowed = re.findall(r"'([^']*)'", choice.group(3))
            close = closest(choice.group(2), allowed)
            return message + (f" (did you mean {close}?)" if close else "")
        if message.startswith("unrecognized arguments: "):
            options = [o for o in self._option_string_actions if o.startswith("--")]
            hints = []
            for token in message.split(": ", 1)[1].split():
                if token.startswith("--"):
                    close = closest(token.split("=", 1)[0], options)
                    if close:
                        hints.append(f"{token.split('=', 1)[0]}: did you mean {close}?")
            if hints:
                return f"{message} ({'; '.join(hints)})"
        return message


def script_parser(doc: str | None) -> Parser:
    """The parser of a script in ``scripts/``: one-line errors with suggestions, defaults shown.

    The description is the first paragraph of the script's docstring ``doc``, whole (not cut
    at its first line break); ``--help`` prints it and every option, and runs nothing.
    """
    first = " ".join((doc or "").strip().split("\n\n")[0].split())
    return Parser(description=first, formatter_class=_DefaultsShown)


def add_markdown(parser: argparse.ArgumentParser) -> None:
    """``--markdown``: a script prints its output as the fenced block the docs hold."""
    parser.add_argument(
        "--markdown",
        action="store_true",
        help="print the output as a fenced block, as docs/physics.md holds it "
        "(scripts/dev/check_docs.py --tables pastes it there)",
    )


def print_fenced(measure, args: argparse.Namespace) -> None:
    """Run ``measure(args)``; with ``args.markdown`` print what it prints as a fenced block."""
    if not args.markdown:
        measure(args)
        return
    import contextlib
    import io

    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        measure(args)
    print("```\n" + buf.getvalue().rstrip("\n") + "\n```")


def timed(value: float, width: int, decimals: int = 0) -> str:
    """A measured time or rate, right-aligned in ``width``, marked ``~`` as varying run to run.

    The docs' generated tables compare every other figure exactly; ``scripts/dev/check_docs.py``
    compares these only in their place (a machine's speed drifts, a payoff does not).
    """
    return f"~{value:.{decimals}f}".rjust(width)


class _DefaultsShown(argparse.HelpFormatter):
    """Appends ``(default: X)`` to an option's help unless it has no default or says its own."""

    def _get_help_string(self, action: argparse.Action) -> str:
        text = action.help or ""
        nothing = action.default is None or action.default is False
        if nothing or action.default is argparse.SUPPRESS or "(default" in text:
            return text
        return f"{text} (default: %(default)s)" if action.option_strings else text


def pose(text: str) -> tuple[float, ...]:
    """An option type: ``X,Y`` or ``X,Y,PHI`` (finite numbers; [units, rad])."""
    parts = text.split(",")
    try:
        values = tuple(float(v) for v in parts)
    except ValueError:
        values = ()
    if len(values) not in (2, 3):
        raise argparse.ArgumentTypeError(f"expected X,Y or X,Y,PHI (numbers), got {text!r}")
    if not all(math.isfinite(v) for v in values):
        raise argparse.ArgumentTypeError(f"must be finite numbers, got {text!r}")
    return values


def finite(text: str) -> float:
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


def check_writable(flag: str, directory: Path) -> None:
    """Refuse (one line naming ``flag``) a directory that is missing or cannot be written."""
    if not directory.is_dir():
        raise UsageError(f"{flag}: {directory} is not an existing directory")
    if not os.access(directory, os.W_OK | os.X_OK):
        raise UsageError(f"{flag}: {directory} is not writable")


def print_json(obj: object) -> None:
    """Print ``obj`` as standard JSON (NaN as ``null``: :func:`sim.util.atomic.json_text`)."""
    from sim.util.atomic import json_text

    sys.stdout.write(json_text(obj) + "\n")


def number_in(
    low: float | None = None, high: float | None = None, low_open: bool = False
) -> Callable[[str], float]:
    """An option type: a finite number within the bounds (as ``sim.util.validate``)."""

    def parse(text: str) -> float:
        value = finite(text)
        error = number_error(value, low, high, low_open=low_open)
        if error is not None:
            raise argparse.ArgumentTypeError(error)
        return value

    return parse


position_noise = number_in(0.0, MAX_POSITION_NOISE)
heading_noise = number_in(0.0, MAX_HEADING_NOISE)
friction = number_in(*FRICTION_RANGE)
separation = number_in(*WHEEL_SEPARATION_RANGE, low_open=True)


def latency(text: str) -> int:
    """Tracker latency [control periods]."""
    value = non_negative_int(text)
    error = integer_error(value, 0, MAX_LATENCY)
    if error is not None:
        raise argparse.ArgumentTypeError(error)
    return value


def add_backend_args(p: argparse.ArgumentParser, gui: bool = True) -> None:
    """``--backend`` and the physics options (``--drive``, ``--friction``, the tracker's, ...)."""
    from sim.physics import ROBOT_CONTACT, PhysicsParams
    from sim.physics.params import ENGINES
    from sim.registry import BACKENDS

    d = PhysicsParams()
    g = p.add_argument_group("backend (the physics options apply to --backend physics)")
    choices = (
        ("--backend", BACKENDS, "kinematic", "ideal unicycles or PyBullet Husky-like robots"),
        (
            "--engine",
            ENGINES,
            None,
            "the physics engine: pybullet (the default) or mujoco (the same URDF; pip install "
            "'.[mujoco]')",
        ),
        (
            "--drive",
            ("calibrated", "uncalibrated"),
            "calibrated",
            "wheel-separation multiplier: the engine's calibrated one or 1.0",
        ),
        (
            "--robot-contact",
            ROBOT_CONTACT,
            None,
            "the chassis pass through each other and "
            "capture is the 2-unit centre rule (pass, the default), or they collide and a touch "
            "also counts as capture (capture)",
        ),
    )
    choices += (
        (
            "--tracker-filter",
            FILTERS,
            None,
            "what the players see: the raw tracker fixes (none, the default) or a "
            "constant-velocity Kalman filter's estimate (kalman)",
        ),
    )
    for flag, allowed, default, text in choices:
        shown = f" (default: {default})" if default is not None else ""
        g.add_argument(flag, choices=allowed, default=default, help=text + shown)
    low, high = WHEEL_SEPARATION_RANGE
    values = (
        (
            "--wheel-separation",
            separation,
            "S",
            f"wheel-separation multiplier, in ({low:g}, {high:g}] (overrides --drive)",
        ),
        (
            "--friction",
            friction,
            "MU",
            "floor friction coefficient, in [{:g}, {:g}] (default: {:g})".format(
                *FRICTION_RANGE, d.floor_friction
            ),
        ),
        (
            "--position-noise",
            position_noise,
            "M",
            f"tracker position noise, std [m], in [0, {MAX_POSITION_NOISE:g}] "
            f"(default: {d.tracker.position_noise:g})",
        ),
        (
            "--heading-noise",
            heading_noise,
            "RAD",
            f"tracker heading noise, std [rad], in [0, pi] (default: {d.tracker.heading_noise:g})",
        ),
        (
            "--latency",
            latency,
            "N",
            f"tracker latency in 10 ms control periods, in "
            f"[0, {MAX_LATENCY}] (default: {d.tracker.latency})",
        ),
    )
    values += (
        (
            "--filter-position-noise",
            position_noise,
            "M",
            "the position noise the Kalman filter assumes, std [m] (default: the tracker's)",
        ),
        (
            "--filter-heading-noise",
            heading_noise,
            "RAD",
            "the heading noise the Kalman filter assumes, std [rad] (default: the tracker's)",
        ),
        (
            "--filter-acceleration",
            number_in(0.0, MAX_FILTER_ACCELERATION),
            "M/S2",
            f"the Kalman filter's acceleration std [m/s^2], in [0, {MAX_FILTER_ACCELERATION:g}] "
            f"(default: {d.tracker.filter_acceleration:g})",
        ),
        (
            "--filter-turn-acceleration",
            number_in(0.0, MAX_FILTER_TURN_ACCELERATION),
            "RAD/S2",
            "the Kalman filter's angular acceleration std [rad/s^2], in "
            f"[0, {MAX_FILTER_TURN_ACCELERATION:g}] "
            f"(default: {d.tracker.filter_turn_acceleration:g})",
        ),
    )
    for flag, kind, metavar, text in values:
        g.add_argument(flag, type=kind, metavar=metavar, help=text)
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

    params = PhysicsParams.for_engine(getattr(args, "engine", None) or "pybullet")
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
        for name in (
            "position_noise",
            "heading_noise",
            "latency",
            "filter_position_noise",
            "filter_heading_noise",
            "filter_acceleration",
            "filter_turn_acceleration",
        )
        if getattr(args, name) is not None
    }
    if args.tracker_filter is not None:
        tracker["filter"] = args.tracker_filter
    if tracker:
        changes["tracker"] = replace(params.tracker, **tracker)
    return replace(params, **changes)


PHYSICS_FLAGS = (
    "engine",
    "wheel_separation",
    "robot_contact",
    "friction",
    "position_noise",
    "heading_noise",
    "latency",
    "tracker_filter",
    "filter_position_noise",
    "filter_heading_noise",
    "filter_acceleration",
    "filter_turn_acceleration",
)


def check_backend_args(args: argparse.Namespace) -> None:
    if args.backend != "physics":
        for name in PHYSICS_FLAGS:
            if getattr(args, name) is not None:
                flag = "--" + name.replace("_", "-")
                raise UsageError(f"{flag}: only with --backend physics")
        if args.drive != "calibrated":
            raise UsageError("--drive: only with --backend physics")
    if args.tracker_filter != "kalman":
        # The filter's settings would be ignored without the filter: refuse, do not drop them.
        for name in PHYSICS_FLAGS[PHYSICS_FLAGS.index("filter_position_noise") :]:
            if getattr(args, name) is not None:
                flag = "--" + name.replace("_", "-")
                raise UsageError(f"{flag}: only with --tracker-filter kalman")
    check_gui(args)


def check_gui(args: argparse.Namespace) -> None:
    if getattr(args, "gui", False):
        if args.backend != "physics":
            raise UsageError("--gui: only with --backend physics")
        if getattr(args, "engine", None) == "mujoco":
            raise UsageError("--gui: only with --engine pybullet (MuJoCo runs headless here)")
        if not has_display():
            raise UsageError(
                "--gui: needs a display, and DISPLAY and WAYLAND_DISPLAY are unset (run headless)"
            )


def int_at_least(low: int):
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


positive_int = int_at_least(1)
non_negative_int = int_at_least(0)


def decay_factor(text: str) -> float:
    value = finite(text)
    if not 0.0 < value <= 1.0:
        raise argparse.ArgumentTypeError(f"must lie in (0, 1], got {value:g}")
    return value


class Progress:
    """A tqdm bar on a terminal, silence otherwise; ``to(done, total)`` moves it."""

    def __init__(self, total: int, unit: str, desc: str) -> None:
        from tqdm import tqdm

        # No monitor thread: a process with one thread may fork its workers
        # (learning.train.pool).
        tqdm.monitor_interval = 0
        self._bar = tqdm(
            total=total, unit=unit, desc=desc, disable=not sys.stderr.isatty(), leave=False
        )

    def to(self, done: int, total: int) -> None:
        self._bar.update(done - self._bar.n)

    def postfix(self, text: str) -> None:
        self._bar.set_postfix_str(text, refresh=False)

    def __enter__(self) -> Progress:
        return self

    def __exit__(self, *exc: object) -> None:
        self._bar.close()


# -- options several subcommands declare -------------------------------------------------------


def add_guard(p: argparse.ArgumentParser, default: str | None = None, table: bool = False) -> None:
    """``--guard {optimal,irrational}``: required unless ``default`` is given.

    ``table`` adds the choice ``table``: a learned guard read from ``--guard-qtable``.
    """
    from sim.core.policies import GUARDS

    choices = sorted(GUARDS) + (["table"] if table else [])
    also = "; table: a learned guard (--guard-qtable)" if table else ""
    if default is None:
        p.add_argument("--guard", choices=choices, required=True, help=f"guard strategy{also}")
    else:
        p.add_argument(
            "--guard",
            choices=choices,
            default=default,
            help=f"guard strategy (default: {default}){also}",
        )
    if table:
        p.add_argument(
            "--guard-qtable",
            type=Path,
            metavar="FILE",
            help="a learned guard's table (.npz, from territory train --learn guard) for "
            "--guard table",
        )


def teams(text: str) -> str:
    """An ``NvM`` team shape, ``1 <= N, M <= 8`` (docs/rules.md §6)."""
    from sim.team.rules import parse_teams

    try:
        parse_teams(text)
    except ConfigError as err:
        raise argparse.ArgumentTypeError(str(err).removeprefix("teams: ")) from None
    return text


def add_frame(p: argparse.ArgumentParser) -> None:
    """``--frame``: the action frame of a learning guard (``territory train`` and ``online``)."""
    from learning.guard import FRAMES

    p.add_argument(
        "--frame",
        choices=list(FRAMES),
        help="a learning guard's actions: headings relative to its bearing to the invader "
        "(default; a zero actor is the irrational guard), global headings, or relative to "
        "its bearing to M* (radius-aware: a zero actor is the optimal-r guard, a prior)",
    )


def add_teams(p: argparse.ArgumentParser, what: str) -> None:
    """``--teams NvM`` (default ``1v1``): ``what`` says what the N invaders do."""
    p.add_argument(
        "--teams",
        type=teams,
        default="1v1",
        metavar="NvM",
        help=f"N invaders against M guards, 1 <= N, M <= 8, on the kinematic model: {what} "
        "(docs/rules.md §6; default: 1v1, the two-player game)",
    )


def check_team_kinematic(args: argparse.Namespace, does: str) -> None:
    """Refuse a ``--teams`` run off the kinematic model or against a guard with no team form.

    ``does`` is what the command does there (``"trains"``, ``"evaluates"``).
    """
    from sim.team.rules import TEAM_GUARDS

    if args.backend != "kinematic":
        raise UsageError(f"--backend: --teams {args.teams} {does} on kinematic only")
    if args.guard not in TEAM_GUARDS:
        raise UsageError(
            f"--guard: --teams {args.teams} takes one of {', '.join(TEAM_GUARDS)}, "
            f"got {args.guard!r}"
        )


def add_seed(
    p: argparse.ArgumentParser, help: str = "root seed (default: 0)", default: int = 0
) -> None:
    """``--seed S``: an integer >= 0, default ``default``."""
    p.add_argument("--seed", type=non_negative_int, default=default, metavar="S", help=help)


def add_out(p: argparse.ArgumentParser, default_text: str, default: Path | None = None) -> None:
    """``--out DIR``; ``default_text`` says what the default is."""
    p.add_argument(
        "--out",
        type=Path,
        default=default,
        metavar="DIR",
        help=f"output directory (default: {default_text})",
    )


def add_json(
    p: argparse.ArgumentParser, help: str = "print the summary as one JSON object"
) -> None:
    """``--json``: print the summary as JSON instead of text."""
    p.add_argument("--json", action="store_true", help=help)


def add_workers(p: argparse.ArgumentParser, help: str) -> None:
    """``--workers N``: a positive integer."""
    p.add_argument("--workers", type=positive_int, metavar="N", help=help)


def add_executor_args(p: argparse.ArgumentParser, units: str) -> None:
    """``--executor {process,ray}``, ``--workers N`` and ``--address ADDR``: where ``units`` run."""
    p.add_argument(
        "--executor",
        choices=["process", "ray"],
        default="process",
        help=f"run the {units} on a local process pool (default) or on Ray "
        "(pip install .[cluster])",
    )
    add_workers(p, "processes, or Ray tasks at once (default: all cores, or the cluster's CPUs)")
    p.add_argument(
        "--address",
        metavar="ADDR",
        help="Ray cluster to connect to, e.g. HOST:6379 (default: start a local one)",
    )


def check_executor_args(args: argparse.Namespace) -> None:
    """Refuse ``--address`` without Ray, and Ray when it is not installed, before any work."""
    from learning.experiments.infra.executor import check_executor

    if args.address is not None and args.executor != "ray":
        raise UsageError("--address: only with --executor ray")
    try:
        check_executor(args.executor, args.address)
    except ConfigError as err:
        raise UsageError(f"--executor: {err}") from None


def executor_options(args: argparse.Namespace) -> dict[str, Any]:
    """``executor``, ``workers`` and ``address`` as the library functions take them."""
    return {"executor": args.executor, "workers": args.workers, "address": args.address}
