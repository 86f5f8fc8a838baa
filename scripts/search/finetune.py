"""Fine-tuning a sim-trained table on robots that differ from the model it was trained on.

For each world (the default robots, the uncalibrated drive, a wet floor) and guard: the median
table of a ``--preset`` training played frozen (``--games`` games), fine-tuned online from it
and learned online from a fresh table, each online setup over ``--sessions`` replicate
sessions. With ``--preset paper`` (FQL) fine-tuning is ``--schedule finetune`` and the fresh
start the paper's protocol; with ``--preset improved`` (the actor-critic) both run its online
schedule, the first warm-started from the table. Prints the last-20 level of each with its
95 % interval over the sessions, and the reach counts.

    python scripts/search/finetune.py [--preset paper] [--sessions 5] [--games 20] [--seed 0]
                               [--out runs/finetune] [--quick]
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

from learning.cli.common import non_negative_int, positive_int, script_parser
from learning.experiments.judge.evaluate import evaluate_table
from learning.experiments.online.config import ONLINE_PRESETS, SessionConfig
from learning.experiments.online.replicates import run_replicates
from learning.experiments.runs.train_outputs import write_training
from learning.presets import preset
from learning.train.run import run_training
from sim.physics import PhysicsParams
from sim.util.stats import format_interval, mean_interval

WORLDS = {
    "default robots": PhysicsParams(),
    "uncalibrated drive (s = 1)": PhysicsParams(wheel_separation=1.0),
    "wet floor (friction 0.3)": PhysicsParams(floor_friction=0.3),
}
GAMES = {"optimal": 100, "irrational": 50}
QUICK = {"sessions": 1, "online": 3, "games": 2, "epochs": 20}
"""``--quick``: replicate sessions, games per session, frozen games and training epochs."""


def run(
    sessions: int,
    games: int,
    seed: int,
    out: Path,
    guards=("optimal", "irrational"),
    epochs: int = 400,
    online_games: dict[str, int] | None = None,
    preset_name: str = "paper",
):
    """Print and return ``{(world, guard): {"frozen": ..., "finetune": ..., "zero": ...}}``."""
    results = {}
    online_games = online_games or GAMES
    for guard in guards:
        study = run_training(preset(preset_name, guard=guard, seed=seed, epochs=epochs))
        fql = study.config.learner == "fql"
        learner = ONLINE_PRESETS["paper" if fql else "improved"]
        train = write_training(study, out / f"train-{guard}")
        table_path = train["qtables"][train["median_run"]]
        for w, (world, physics) in enumerate(WORLDS.items()):
            frozen = evaluate_table(
                study.median_table(), guard, "physics", games, seed, physics, workers=2
            )
            row = {"frozen": mean_interval(frozen.payoffs), "frozen_reached": frozen.summary()}
            for kind in ("finetune", "zero"):
                config = SessionConfig(
                    guard=guard,
                    games=online_games[guard],
                    seed=seed,
                    physics=physics,
                    schedule="finetune" if kind == "finetune" and fql else "paper",
                    qtable_init=table_path if kind == "finetune" else None,
                    **learner,
                )
                agg = run_replicates(config, sessions, out / f"{guard}-{w}-{kind}")
                row[kind] = agg.summary
            results[(world, guard)] = row
            f, z = row["finetune"], row["zero"]
            print(
                f"{guard:10s} {world:28s} frozen {format_interval(row['frozen'], 3)}, "
                f"reached {row['frozen_reached']['reached']}/{games}; "
                f"fine-tuned {f['level_text']}, reached {f['reached']}/{f['reached_of']}; "
                f"zero start {z['level_text']}, reached {z['reached']}/{z['reached_of']}",
                flush=True,
            )
    return results


def build_parser() -> argparse.ArgumentParser:
    parser = script_parser(__doc__)
    parser.add_argument(
        "--preset",
        choices=("paper", "improved"),
        default="paper",
        help="the training preset of the sim-trained table, and so the learner",
    )
    parser.add_argument(
        "--sessions", type=positive_int, default=5, help="replicate sessions per online setup"
    )
    parser.add_argument(
        "--games", type=positive_int, default=20, help="games of the frozen table's evaluation"
    )
    parser.add_argument(
        "--seed", type=non_negative_int, default=0, help="root seed of training and sessions"
    )
    parser.add_argument(
        "--out",
        type=Path,
        help="output directory (default: runs/finetune, or runs/finetune-quick with --quick)",
    )
    parser.add_argument(
        "--quick",
        action="store_true",
        help=f"a smoke run: {QUICK['sessions']} sessions of {QUICK['online']} games, "
        f"{QUICK['games']} frozen games, {QUICK['epochs']} training epochs (numbers not "
        "comparable with a full run)",
    )
    return parser


def main(argv: list[str] | None = None) -> None:
    args = build_parser().parse_args(argv)
    start = time.perf_counter()
    if args.quick:
        out = args.out or Path("runs/finetune-quick")
        online = dict.fromkeys(GAMES, QUICK["online"])
        run(
            QUICK["sessions"],
            QUICK["games"],
            args.seed,
            out,
            epochs=QUICK["epochs"],
            online_games=online,
            preset_name=args.preset,
        )
    else:
        out = args.out or Path("runs/finetune")
        run(args.sessions, args.games, args.seed, out, preset_name=args.preset)
    print(f"({time.perf_counter() - start:.0f} s; sessions in {out}/)")


if __name__ == "__main__":
    main()
