"""Sim-to-real (paper 7.1) over every table: kinematic-trained Q-tables played greedily on the
model, on the robots (referee's centre rule; calibrated and uncalibrated drive) and on the robots
under the touch rule, 10 games each, with the NE invader beside, against the paper.

Trains the two studies first (``--preset``, default the paper's; ``improved``: the
actor-critic; 10 x 400 epochs) unless ``--train-optimal`` / ``--train-irrational`` name the
directories of earlier ``territory train`` runs.

    python scripts/measure/sim_to_real.py [--preset paper] [--games 10] [--seed 0] \
        [--out runs/sim-to-real]
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

from learning.cli.common import non_negative_int, positive_int, script_parser
from learning.experiments.paper import sim_to_real as s2r
from learning.experiments.runs.train_outputs import write_training
from learning.presets import PRESETS, preset
from learning.train.pool import run_tasks
from learning.train.run import run_training
from sim.util.stats import format_interval

PAPER = {
    ("optimal", "kinematic"): "4.43 (simulation)",
    ("optimal", "physics"): "4.7 +- 0.5 (lab robots)",
    ("irrational", "kinematic"): "reaches (simulation)",
    ("irrational", "physics"): "always reached, < 2 (lab robots)",
}


def trained(
    guard: str, given: Path | None, seed: int, out: Path, runs: int, epochs: int, name: str
) -> dict:
    """The summary of a training (``qtables``, ``median_run``), run now unless given."""
    if given is not None:
        return json.loads((given / "summary.json").read_text())
    config = preset(name, guard=guard, seed=seed, runs=runs, epochs=epochs)
    return write_training(run_training(config), out / f"train-{guard}")


def run(
    games: int = 10,
    seed: int = 0,
    out: Path | None = None,
    given=None,
    workers=None,
    runs: int = 10,
    epochs: int = 400,
    preset_name: str = "paper",
):
    """Evaluate every table on every setup; return the summary of :func:`s2r.summarise`."""
    out = out or Path("runs/sim-to-real")
    given = given or {}
    studies = {
        g: trained(g, given.get(g), seed, out, runs, epochs, preset_name)
        for g in ("optimal", "irrational")
    }
    tables = {g: s["qtables"] for g, s in studies.items()}
    median = {g: s["median_run"] for g, s in studies.items()}
    units = s2r.units(tables, median, games, seed, out)
    results = [r for _, r in run_tasks(s2r.evaluate_unit, units, workers)]
    summary = s2r.summarise(results, median)
    (out / "tables.csv").write_text(s2r.tables_csv_text(summary))
    s2r.plot_gaps(out / "gaps.png", summary)
    return summary


def build_parser() -> argparse.ArgumentParser:
    parser = script_parser(__doc__)
    parser.add_argument(
        "--preset",
        choices=sorted(PRESETS),
        default="paper",
        help="training preset of the tables (when they are trained here)",
    )
    parser.add_argument(
        "--games", type=positive_int, default=10, help="games per table on each setup"
    )
    parser.add_argument(
        "--seed", type=non_negative_int, default=0, help="root seed of training and games"
    )
    parser.add_argument(
        "--out", type=Path, default=Path("runs/sim-to-real"), help="output directory"
    )
    parser.add_argument(
        "--train-optimal",
        type=Path,
        metavar="DIR",
        help="a finished training run vs the optimal guard to take the tables from "
        "(default: train them here)",
    )
    parser.add_argument(
        "--train-irrational",
        type=Path,
        metavar="DIR",
        help="the same for the irrational guard",
    )
    parser.add_argument(
        "--workers",
        type=positive_int,
        metavar="N",
        help="processes the evaluations run on (default: all cores)",
    )
    return parser


def main(argv: list[str] | None = None) -> None:
    args = build_parser().parse_args(argv)
    start = time.perf_counter()
    given = {"optimal": args.train_optimal, "irrational": args.train_irrational}
    summary = run(args.games, args.seed, args.out, given, args.workers, preset_name=args.preset)
    for guard, setups in summary["guards"].items():
        print(f"vs the {guard} guard: per table (median run {summary['median_run'][guard]})")
        print(f"  {'run':>3s}  " + "  ".join(f"{s:>20s}" for s in setups))
        n = len(setups["kinematic"]["tables"])
        for i in range(n):
            cells = []
            for e in setups.values():
                t = e["tables"][i]
                cells.append(f"{t['mean']:7.3f} +- {t['std']:.3f} {t['reached']:2d}r")
            print(f"  {i:3d}  " + "  ".join(f"{c:>20s}" for c in cells))
        for setup, e in setups.items():
            line = f"  {setup:21s} tables' level {format_interval(e['level'], 3)}"
            if "gap" in e:
                line += (
                    f"; gap to the model {format_interval(e['gap'], 3)}, "
                    f"{e['within']} / {len(e['gaps'])} within {s2r.WITHIN}"
                )
                if guard == "irrational":
                    share = e["reach_kept"]
                    line += (
                        f"; the {e['reaching_tables']} tables that reach on the model reach "
                        f"in {100 * share:.0f} % of games"
                    )
            ne = summary["ne"][guard][setup]
            line += f"; NE invader {ne['mean']:.3f} +- {ne['std']:.3f} sd"
            paper = PAPER.get((guard, setup))
            print(line + (f"   (paper: {paper})" if paper else ""))
    print(f"({time.perf_counter() - start:.1f} s; tables.csv and figures in {args.out}/)")


if __name__ == "__main__":
    main()
