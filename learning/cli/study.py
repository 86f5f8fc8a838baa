"""``territory study``: a TOML study file's cells, on a process pool or Ray."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from learning.cli import common

NAME = "study"
HELP = "run a study file: sweeps over traction, tracker noise, latency, drive, ..."
DESCRIPTION = (
    "Run every cell of a TOML study file (a base configuration, axes to "
    "sweep, frozen-table and/or online measurements; the format is in docs/studies.md) "
    "and write results.csv (one row per game), cells.csv and summary.json (mean, std, "
    "95% bootstrap interval per cell) and the figures to --out. Each finished cell is "
    "stored at once; --resume runs only the unfinished ones. A shipped study runs by name "
    "(territory study traction); --plan prints the cells without running any."
)


def add(p: argparse.ArgumentParser) -> None:
    """Declare the options of ``territory study`` on ``p``."""
    p.add_argument(
        "study",
        nargs="+",
        metavar="FILE.toml|NAME",
        help="the study file, or a shipped study by name (drive, finetune, "
        "finetune_improved, noise, traction, traction_engines); several only with --plan",
    )
    p.add_argument(
        "--plan",
        action="store_true",
        help="print each study's cells (per sweep: points x measures x replicates); run nothing",
    )
    p.add_argument(
        "--markdown", action="store_true", help="with --plan: as a Markdown table (docs/studies.md)"
    )
    common.add_executor_args(p, "cells")
    common.add_out(p, "runs/study-NAME")
    p.add_argument(
        "--resume",
        action="store_true",
        help="continue the interrupted study in --out: only unfinished cells run",
    )
    common.add_json(p)
    p.set_defaults(handler=_run_study_file)


def _run_study_file(args: argparse.Namespace) -> int:
    import time

    from learning.experiments.study.outputs import headline_lines
    from learning.experiments.study.run import run_study
    from learning.experiments.study.spec import load_study

    if args.markdown and not args.plan:
        raise common.UsageError("--markdown: only with --plan")
    if args.plan:
        return _print_plan(args)
    if len(args.study) > 1:
        raise common.UsageError(
            f"study: one study at a time (several only with --plan), got {len(args.study)}"
        )
    common.check_executor_args(args)
    spec = load_study(args.study[0])
    out = args.out or Path(f"runs/study-{spec.name}")
    start = time.perf_counter()
    with common.Progress(total=len(spec.cells), unit="cell", desc=f"study {spec.name}") as bar:
        result = run_study(
            spec, out, resume=args.resume, progress=bar.to, **common.executor_options(args)
        )
    s = result.summary
    if args.json:
        common.print_json(s)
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


def _print_plan(args: argparse.Namespace) -> int:
    from learning.experiments.study.spec import load_study, plan_markdown, study_path, study_plan

    paths = [study_path(given) for given in args.study]
    specs = [(path.name, load_study(path)) for path in paths]
    if args.markdown:
        print(plan_markdown(specs))
        return 0
    for file, spec in specs:
        print(f"study {spec.name} ({file}): {len(spec.cells)} cells")
        for name, points, measures, replicates in study_plan(spec):
            cells = points * len(measures) * replicates
            print(
                f"  sweep {name}: {points} points x {len(measures)} measures "
                f"({', '.join(measures)}) x {replicates} replicates = {cells} cells"
            )
    return 0
