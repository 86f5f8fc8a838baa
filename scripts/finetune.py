"""Fine-tuning a sim-trained table on robots that differ from the model it was trained on.

For each world (the default robots, the uncalibrated drive, a wet floor) and guard: the median
table of a ``--preset`` training played frozen (``--games`` games), fine-tuned online from it
and learned online from a fresh table, each online setup over ``--sessions`` replicate
sessions. With ``--preset paper`` (FQL) fine-tuning is ``--schedule finetune`` and the fresh
start the paper's protocol; with ``--preset improved`` (the actor-critic) both run its online
schedule, the first warm-started from the table. Prints the last-20 level of each with its
95 % interval over the sessions, and the reach counts.

    python scripts/finetune.py [--preset paper] [--sessions 5] [--games 20] [--seed 0]
                               [--out runs/finetune]
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

from learning.experiments.evaluate import evaluate_table
from learning.experiments.replicates import run_replicates
from learning.experiments.session_config import ONLINE_PRESETS, SessionConfig
from learning.experiments.stats import format_interval, mean_interval
from learning.experiments.training_outputs import write_training
from learning.presets import preset
from learning.training import run_training
from sim.physics import PhysicsParams

WORLDS = {
    "default robots": PhysicsParams(),
    "uncalibrated drive (s = 1)": PhysicsParams(wheel_separation=1.0),
    "wet floor (friction 0.3)": PhysicsParams(floor_friction=0.3),
}
GAMES = {"optimal": 100, "irrational": 50}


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


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--preset", choices=("paper", "improved"), default="paper")
    parser.add_argument("--sessions", type=int, default=5)
    parser.add_argument("--games", type=int, default=20, help="frozen evaluation games")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--out", type=Path, default=Path("runs/finetune"))
    args = parser.parse_args()
    start = time.perf_counter()
    run(args.sessions, args.games, args.seed, args.out, preset_name=args.preset)
    print(f"({time.perf_counter() - start:.0f} s; sessions in {args.out}/)")


if __name__ == "__main__":
    main()
