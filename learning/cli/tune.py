"""``territory tune``: re-run the hyper-parameter searches behind the presets (Optuna)."""

from __future__ import annotations

import argparse
from pathlib import Path

from learning.cli import common

NAME = "tune"
HELP = "re-run the searches behind the presets: resumable Optuna studies"
DESCRIPTION = (
    "Search a preset's settings with a seeded TPE sampler (Optuna): every trial trains on the "
    "model on the preset's tuning seeds and scores its tables greedily from start pairs of the "
    "training region (facl-online: 100 online games a seed). The study lives in --storage and "
    "continues with --resume; --grid plays the grid that chose the shipped setting instead "
    "(the spaces but tuned-fql, facl, facl-online). The best trial is then re-run beside the "
    "shipped preset on evaluation seeds 100-102. Writes tune.json, trials.csv and history.png "
    "to --out."
)


def add(p: argparse.ArgumentParser) -> None:
    """Declare the options of ``territory tune`` on ``p``."""
    # Not learning.experiments.tune.search: its imports (Optuna's helpers, SciPy) are for running.
    from learning.experiments.tune.spaces import MAX_TRIALS, MAX_TUNE_SEED, SPACES, STORAGE_FILE

    p.add_argument(
        "--space",
        choices=list(SPACES),
        required=True,
        help="what to search: tuned-fql (FQL's schedule and K), facl (the actor-critic's "
        "training settings), facl-arena (its schedule trained from anywhere in the arena, "
        "the improved-arena preset's; --epochs 1200 as the preset), facl-anywhere and "
        "facl-anywhere-prior (the aimed-input actor-critics from a zero actor and from ne-r), "
        "facl-guard (the actor-critic guard's schedule against the NE invader), "
        "facl-guard-prior (the radius-aware guard from optimal-r), facl-guard-anywhere (the "
        "aimed-input, global-frame guard from a zero actor), facl-online (its online "
        "schedule)",
    )
    p.add_argument(
        "--trials",
        type=common.positive_int,
        metavar="N",
        help=f"COMPLETE trials the study must hold, in [1, {MAX_TRIALS}] (default: 40)",
    )
    p.add_argument(
        "--grid",
        action="store_true",
        help="play the grid that chose the shipped setting instead of sampling, each point "
        "once (e.g. facl-arena: 8 schedules, each with its own epochs; facl-guard: 27)",
    )
    p.add_argument(
        "--timeout",
        type=common.number_in(0.0, low_open=True),
        metavar="S",
        help="start no trial after S seconds [s] (default: none)",
    )
    common.add_workers(p, "processes running trials at once (default: all cores)")
    common.add_seed(
        p, f"the TPE sampler's seed, in [0, {MAX_TUNE_SEED}]; worker i uses S + i (default: 0)"
    )
    common.add_out(p, "runs/tune-SPACE")
    p.add_argument(
        "--storage",
        metavar="URL",
        help=f"where the study lives: any SQLAlchemy URL, e.g. postgresql://HOST/DB for many "
        f"machines (default: sqlite:///OUT/{STORAGE_FILE})",
    )
    p.add_argument(
        "--resume",
        action="store_true",
        help="continue the study (a stopped or killed one, or join one from another machine)",
    )
    p.add_argument(
        "--runs", type=common.positive_int, help="simulations per tuning seed (default: 10)"
    )
    p.add_argument(
        "--epochs", type=common.positive_int, help="epochs per simulation (default: 400)"
    )
    p.add_argument(
        "--starts",
        type=common.positive_int,
        metavar="K",
        help="start pairs each final table is played from (default: 8)",
    )
    common.add_json(p, "print tune.json as one JSON object")
    p.set_defaults(handler=_run_tune)


TUNE_OPTIONS = tuple("trials timeout workers seed storage resume runs epochs starts grid".split())
"""The options passed on to :func:`learning.experiments.tune.search.tune` by name."""


def _run_tune(args: argparse.Namespace) -> int:
    from learning.experiments.tune.search import summary_lines, tune

    out = args.out or Path(f"runs/tune-{args.space}")
    summary = tune(args.space, out, **{name: getattr(args, name) for name in TUNE_OPTIONS})
    if args.json:
        common.print_json(summary)
    else:
        print("\n".join(summary_lines(summary)))
    return 0
