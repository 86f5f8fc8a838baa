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

from learning.cli import evaluate, online, play, reproduce, study, train, tune
from learning.cli.common import Parser, UsageError
from learning.experiments.executor import ExecutorError
from robots.description import DescriptionError
from sim.validate import ConfigError

SUBCOMMANDS = (play, train, evaluate, online, reproduce, study, tune)
"""The subcommands' modules, in the order ``territory --help`` lists them."""


def build_parser() -> argparse.ArgumentParser:
    """The ``territory`` argument parser with all subcommands."""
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
        command.add(parser.commands[command.NAME])
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``territory`` console script; returns the exit code."""
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.handler(args))
    except (UsageError, ConfigError, DescriptionError) as err:
        sys.stderr.write(f"territory {args.command}: error: {err}\n")
        return 2
    except OSError as err:  # a full disk, a read-only file system, a missing permission
        where = f"{err.filename}: " if err.filename else ""
        sys.stderr.write(f"territory {args.command}: error: {where}{err.strerror or err}\n")
        return 2
    except ExecutorError as err:  # a lost worker or node: what was finished is kept
        sys.stderr.write(f"territory {args.command}: error: {err}\n")
        return 1
    except KeyboardInterrupt:
        sys.stderr.write(f"territory {args.command}: interrupted\n")
        return 130
