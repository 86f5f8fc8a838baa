"""``territory reproduce``: the paper's experiments end to end, and the headline table."""

from __future__ import annotations

import argparse
from pathlib import Path

from learning.cli import common

NAME = "reproduce"
HELP = "reproduce the whole paper and write report.md / report.json"
DESCRIPTION = (
    "The kinematic train-test study for both guards, the reach test, the "
    "sim-to-real evaluation on the physics robots and the online sessions; writes "
    "report.md (every table and figure) and report.json to --out and prints the "
    "headline table. Re-running continues an interrupted reproduction."
)


def add(p: argparse.ArgumentParser) -> None:
    """Declare the options of ``territory reproduce`` on ``p``."""
    p.add_argument(
        "--quick",
        action="store_true",
        help="a reduced version: every stage at a tiny size, a check of the pipeline (about 30 s)",
    )
    from learning.presets import EVALUATION_SEED

    common.add_seed(
        p,
        f"root seed (default: {EVALUATION_SEED}, held out from every search that chose a "
        "preset; a seed a search used is reported as such)",
        default=EVALUATION_SEED,
    )
    common.add_out(p, "runs/reproduce or runs/reproduce-quick")
    common.add_executor_args(p, "evaluations and online sessions")
    common.add_json(p, "print report.json's content")
    p.set_defaults(handler=_run_reproduce)


def _run_reproduce(args: argparse.Namespace) -> int:
    from learning.experiments.paper.reproduce import headline_text, run_reproduce

    common.check_executor_args(args)
    out = args.out or Path("runs/reproduce-quick" if args.quick else "runs/reproduce")
    report = run_reproduce(out, quick=args.quick, seed=args.seed, **common.executor_options(args))
    if args.json:
        common.print_json(report)
    else:
        print(headline_text(report))
        print(f"\nwrote {out}/report.md ({report['wall_s']:.0f} s)")
    return 0
