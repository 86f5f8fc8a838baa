"""What the FQL invader converges to: the myopic heading of the reward, eq. (12).

The learner's fuzzy state (theta, d1, d2) holds positions only, and a chosen heading moves
the robot only once the steering rule has turned it, so with the paper's discount decaying
to ~0 within 50 epochs the Q-values end up ranking headings by their *immediate* reward
``r = K delta_IT - J delta_IG``. Per step that is maximised by heading along
``K u_T + J u_away`` (unit vectors to the territory and away from the guard). This script
plays that fixed blend policy against the optimal guard for a range of ``K / J`` and prints
the payoffs beside the NE benchmark: the paper's K/J = 2 gives about the paper's FQL payoff,
and K/J = 3 comes within 0.1 of NE, which is what the ``tuned-fql`` preset uses.

    python scripts/search/myopic_blend.py
"""

from __future__ import annotations

import argparse
import math

from learning.cli.common import script_parser
from learning.train.config import REACH_TEST_INVADER
from learning.train.invader import ne_benchmark
from sim.core.backend import KinematicBackend
from sim.core.config import DEFAULT_GUARD_START, DEFAULT_INVADER_START, GameConfig
from sim.core.game import play_game
from sim.core.kinematics import steer
from sim.core.policies import GameState, Guard, Pose


class BlendInvader:
    """Heads along ``K u_T + J u_away``; steers with the shared rule."""

    name = "blend"

    def __init__(self, config: GameConfig, ratio: float) -> None:
        self.c = config
        self.ratio = ratio

    def reset(self) -> None:
        pass

    def observe(self, state: GameState, next_state: GameState, done: bool) -> None:
        pass

    def command(self, state: GameState) -> float:
        i, g = state
        tx, ty = self.c.territory_x - i.x, self.c.territory_y - i.y
        nt = math.hypot(tx, ty)
        ax, ay = i.x - g.x, i.y - g.y
        na = math.hypot(ax, ay)
        heading = math.atan2(self.ratio * ty / nt + ay / na, self.ratio * tx / nt + ax / na)
        return steer(heading, i.phi, self.c.max_turn_rate, self.c.dt)


def run(ratios=(1, 2, 2.5, 3, 4, 5, 8, 15, 100)) -> list[tuple[float, float, str, float, str]]:
    """``(K/J, payoff from (5,5), outcome, payoff from (7,7), outcome)`` per ratio."""
    c = GameConfig()
    rows = []
    guard_start = Pose(*DEFAULT_GUARD_START, 0.0)
    for r in ratios:
        a, b = (
            play_game(
                KinematicBackend(c),
                BlendInvader(c, r),
                Guard(c, "optimal"),
                Pose(*start, 0.0),
                guard_start,
            )
            for start in (DEFAULT_INVADER_START, REACH_TEST_INVADER)
        )
        rows.append((r, a.payoff, a.outcome, b.payoff, b.outcome))
    return rows


def build_parser() -> argparse.ArgumentParser:
    return script_parser(__doc__)  # no options: --help describes the script and runs nothing


def main(argv: list[str] | None = None) -> None:
    build_parser().parse_args(argv)
    print(f"NE invader vs optimal guard from (5,5): {ne_benchmark('optimal'):.3f}")
    print(" K/J   payoff (5,5)         payoff (7,7)")
    for r, pa, oa, pb, ob in run():
        print(f"{r:5g}   {pa:6.3f} {oa:9s}   {pb:6.3f} {ob}")


if __name__ == "__main__":
    main()
