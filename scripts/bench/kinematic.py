"""Speed of the kinematic game: compiled whole-game loop vs the plain per-step Python runner.

Both play the NE invader against the optimal guard from the paper's test positions (identical
games: a test checks it). Prints control steps per second of each and their ratio.

    python scripts/bench/kinematic.py [--seconds 2]
"""

from __future__ import annotations

import argparse
import os
import time

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

from learning.cli.common import number_in, script_parser
from learning.kernels.pair import CompiledGames
from sim.core.backend import KinematicBackend
from sim.core.config import GameConfig
from sim.core.game import play_game
from sim.core.policies import GUARD_OPTIMAL, INVADER_NE, FixedInvader, Guard, Pose

I0, G0 = Pose(5.0, 5.0, 0.0), Pose(5.0, 25.0, 0.0)


def _rate(play_one, seconds: float) -> tuple[float, int]:
    steps = games = 0
    start = time.perf_counter()
    while True:
        steps += play_one()
        games += 1
        elapsed = time.perf_counter() - start
        if elapsed >= seconds:
            return steps / elapsed, games


def run(seconds: float = 2.0) -> dict[str, float]:
    """Measure both loops for about ``seconds`` each; return the figures."""
    config = GameConfig()
    games = CompiledGames(config)
    games.play(INVADER_NE, GUARD_OPTIMAL, I0, G0)  # load or build the compiled code first

    def compiled() -> int:
        return games.play(INVADER_NE, GUARD_OPTIMAL, I0, G0)[1]

    def plain() -> int:
        invader = FixedInvader(config, "ne", compiled=False)
        guard = Guard(config, "optimal", compiled=False)
        rec = play_game(KinematicBackend(config), invader, guard, I0, G0)
        return rec.steps

    fast, n_fast = _rate(compiled, seconds)
    slow, n_slow = _rate(plain, seconds)
    return {
        "compiled_steps_per_s": fast,
        "plain_python_steps_per_s": slow,
        "ratio": fast / slow,
        "compiled_games": n_fast,
        "plain_games": n_slow,
    }


def build_parser() -> argparse.ArgumentParser:
    parser = script_parser(__doc__)
    parser.add_argument(
        "--seconds",
        type=number_in(0.0, low_open=True),
        default=2.0,
        help="time budget of each loop's timing [s]",
    )
    return parser


def main(argv: list[str] | None = None) -> None:
    figures = run(build_parser().parse_args(argv).seconds)
    print("kinematic game, NE invader vs optimal guard, (5,5) vs (5,25), one core")
    print(f"  compiled whole-game loop : {figures['compiled_steps_per_s']:>12,.0f} steps/s")
    print(f"  plain per-step Python    : {figures['plain_python_steps_per_s']:>12,.0f} steps/s")
    print(f"  ratio                    : {figures['ratio']:>12.1f} x")


if __name__ == "__main__":
    main()
