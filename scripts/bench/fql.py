"""Speed of the learning game loops: compiled whole-game loop vs plain per-step Python.

Both run the same workload, the first ``--epochs`` epochs of simulation 0 of the paper's
study against the optimal guard (a training game with learning and exploration, then a
greedy test game, per epoch), and produce identical payoffs and Q-tables (checked here and
in tests/test_equivalence.py). Prints control steps per second of each on one core and the
ratio, then each learner's compiled steps per second (and its time per step against the
paper's FQL), then the whole study on all cores.

    python scripts/bench/fql.py [--epochs 5] [--seconds 2]
"""

from __future__ import annotations

import argparse
import os
import time

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numpy as np

from learning.cli.common import number_in, positive_int, script_parser
from learning.train.config import LEARNERS, TrainingConfig
from learning.train.run import run_simulation, run_training


def _simulate(config: TrainingConfig, engine: str, epochs: int):
    seed = np.random.SeedSequence(config.seed).spawn(1)[0]
    return run_simulation(config, 0, seed, engine=engine, epochs=epochs)


def run(epochs: int = 5, seconds: float = 2.0, study: bool = True) -> dict[str, float]:
    """Measure; return the figures."""
    config = TrainingConfig(guard="optimal")
    reference = _simulate(config, "compiled", epochs)  # also loads the compiled code
    steps = repeats = 0
    start = time.perf_counter()
    while time.perf_counter() - start < seconds or repeats == 0:
        steps += _simulate(config, "compiled", epochs).steps
        repeats += 1
    compiled = steps / (time.perf_counter() - start)

    start = time.perf_counter()
    plain_sim = _simulate(config, "plain", epochs)
    plain = plain_sim.steps / (time.perf_counter() - start)
    if not (
        np.array_equal(plain_sim.q, reference.q)
        and np.array_equal(plain_sim.test_payoffs, reference.test_payoffs)
    ):
        raise SystemExit("compiled and plain loops disagree: the benchmark is void")

    learners = {}
    for learner in LEARNERS:
        cfg = TrainingConfig(guard="optimal", learner=learner)
        _simulate(cfg, "compiled", epochs)  # compiles
        steps = repeats = 0
        start = time.perf_counter()
        while time.perf_counter() - start < seconds or repeats == 0:
            steps += _simulate(cfg, "compiled", epochs).steps
            repeats += 1
        learners[learner] = steps / (time.perf_counter() - start)
    figures = {
        "epochs": epochs,
        "learner_steps_per_s": learners,
        "steps_per_simulation_prefix": reference.steps,
        "compiled_steps_per_s": compiled,
        "plain_python_steps_per_s": plain,
        "ratio": compiled / plain,
    }
    if study:
        result = run_training(config)
        total = sum(s.steps for s in result.simulations)
        figures.update(
            study_wall_s=result.wall_s,
            study_steps=total,
            study_steps_per_s=total / result.wall_s,
            study_workers=os.cpu_count() or 1,
        )
    return figures


def build_parser() -> argparse.ArgumentParser:
    parser = script_parser(__doc__)
    parser.add_argument(
        "--epochs",
        type=positive_int,
        default=5,
        help="epochs of the workload both loops run (the first epochs of one simulation)",
    )
    parser.add_argument(
        "--seconds",
        type=number_in(0.0, low_open=True),
        default=2.0,
        help="time budget of each compiled timing [s]",
    )
    return parser


def main(argv: list[str] | None = None) -> None:
    args = build_parser().parse_args(argv)
    f = run(args.epochs, args.seconds)
    print(
        f"FQL learning loop vs optimal guard: first {f['epochs']} epochs of a simulation "
        f"({f['steps_per_simulation_prefix']:,} control steps), one core"
    )
    print(f"  compiled whole-game loop : {f['compiled_steps_per_s']:>12,.0f} steps/s")
    print(f"  plain per-step Python    : {f['plain_python_steps_per_s']:>12,.0f} steps/s")
    print(f"  ratio                    : {f['ratio']:>12.1f} x   (identical Q-tables)")
    fql = f["learner_steps_per_s"]["fql"]
    for learner, rate in f["learner_steps_per_s"].items():
        print(
            f"  {learner:<5} compiled loop     : {rate:>12,.0f} steps/s, "
            f"{fql / rate:.2f} x the paper FQL's time per step"
        )
    print(
        f"whole study, 10 runs x 400 epochs on {f['study_workers']} threads: "
        f"{f['study_steps']:,} steps in {f['study_wall_s']:.2f} s = "
        f"{f['study_steps_per_s']:,.0f} steps/s"
    )


if __name__ == "__main__":
    main()
