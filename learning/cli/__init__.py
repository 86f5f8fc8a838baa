"""``territory``: the command line, one module per subcommand.

Thin: each module parses its options, checks them and calls the library; the options several
subcommands share are declared once, in :mod:`learning.cli.common`. Every bad input ends in
one line on stderr naming the argument and its allowed range, exit code 2, no traceback, and
nothing written.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence

from learning.cli import evaluate, league, online, play, reproduce, study, train, tune
from learning.cli.common import Parser, UsageError
from sim.util.validate import ConfigError

SUBCOMMANDS = (play, train, evaluate, league, online, reproduce, study, tune)
"""The subcommands' modules, in the order ``territory --help`` lists them."""


def build_parser(only: str | None = None) -> argparse.ArgumentParser:
    """The ``territory`` argument parser with all subcommands.

    ``only``: declare the options of that subcommand alone; the others are listed (for
    ``territory --help``) but empty. Declaring a subcommand's options imports what their
    choices come from, which costs a command line more than some commands take to run.
    """
    parser = Parser(
        prog="territory",
        description="Guarding a territory: a fuzzy Q-learning invader against a faster guard.",
    )
    sub = parser.add_subparsers(dest="command", required=True, parser_class=Parser)
    parser.commands = {}  # name -> its parser, which reports its own unrecognized options
    for command in SUBCOMMANDS:
        parser.commands[command.NAME] = sub.add_parser(
            command.NAME, help=command.HELP, description=command.DESCRIPTION
        )
        if only is None or only == command.NAME:
            command.add(parser.commands[command.NAME])
    return parser


def _chosen(argv: Sequence[str]) -> str | None:
    """The subcommand ``argv`` runs (its first word), or None when it names none."""
    names = {command.NAME for command in SUBCOMMANDS}
    return argv[0] if argv and argv[0] in names else None


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``territory`` console script; returns the exit code."""
    argv = sys.argv[1:] if argv is None else list(argv)
    parser = build_parser(only=_chosen(argv))
    args = parser.parse_args(argv)
    try:
        return int(args.handler(args))
    except (UsageError, ConfigError) as err:
        sys.stderr.write(f"territory {args.command}: error: {err}\n")
        return 2
    except OSError as err:  # a full disk, a read-only file system, a missing permission
        where = f"{err.filename}: " if err.filename else ""
        sys.stderr.write(f"territory {args.command}: error: {where}{err.strerror or err}\n")
        return 2
    except Exception as err:
        code = _exit_code(err)
        if code is None:
            raise
        sys.stderr.write(f"territory {args.command}: error: {err}\n")
        return code
    except KeyboardInterrupt:
        sys.stderr.write(f"territory {args.command}: interrupted\n")
        return 130


_LOADED_ERRORS = (
    ("robots.description", "DescriptionError", 2),  # a robot description that does not load
    (
        "learning.experiments.infra.executor",
        "ExecutorError",
        1,
    ),  # a lost worker: finished work kept
)
"""Errors reported in one line, with their exit codes, from modules not every command loads."""


def _exit_code(err: Exception) -> int | None:
    """The exit code of an error reported in one line, or None for an unexpected one.

    A module that was never imported cannot have raised its error, so the classes are looked
    up among the loaded modules instead of importing them (tens of ms each) on every start.
    """
    for module, name, code in _LOADED_ERRORS:
        loaded = sys.modules.get(module)
        if loaded is not None and isinstance(err, getattr(loaded, name)):
            return code
    return None
