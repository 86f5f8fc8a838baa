"""What the FQL invader converges to: the myopic heading of the reward, eq. (12).

The learner's fuzzy state (theta, d1, d2) holds positions only, and a chosen heading moves the
robot only once the steering rule has turned it, so with the paper's discount decaying to ~0
within 50 epochs the Q-values end up ranking headings by their *immediate* reward
``r = K delta_IT - J delta_IG``. Per step that is maximised by heading along
``K u_T + J u_away`` (unit vectors to the territory and away from the guard). This test plays
that fixed blend against the optimal guard for each ``K / J`` of docs/results.md's table: the
paper's K/J = 2 gives about the paper's FQL payoff, K/J = 3 comes within 0.1 of NE (what the
``tuned-fql`` preset uses), and a large K/J runs straight at the territory.
"""

import math

import pytest

from learning.train.config import REACH_TEST_INVADER
from learning.train.invader import ne_benchmark
from sim.core.backend import KinematicBackend
from sim.core.config import DEFAULT_GUARD_START, DEFAULT_INVADER_START, GameConfig
from sim.core.game import play_game
from sim.core.kinematics import steer
from sim.core.policies import GameState, Guard, Pose


class BlendInvader:
    """Heads along ``K u_T + J u_away`` with ``K / J = ratio``; steers with the shared rule."""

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


# docs/results.md, "Why the gap stays": K/J -> payoff [units] from (5, 5) and from (7, 7).
TABLE = {
    1: (12.342, 9.565),
    2: (4.358, 2.257),
    2.5: (4.123, 1.992),
    3: (4.063, 2.000),
    4: (4.094, 1.990),
    5: (4.148, 1.994),
    8: (4.294, 1.998),
    15: (4.435, 1.990),
    100: (4.595, 1.994),
}


@pytest.mark.parametrize("ratio", TABLE)
def test_the_blend_plays_the_documented_payoffs(ratio):
    c = GameConfig()
    guard_start = Pose(*DEFAULT_GUARD_START, 0.0)
    payoffs = [
        play_game(
            KinematicBackend(c), BlendInvader(c, ratio), Guard(c, "optimal"),
            Pose(*start, 0.0), guard_start,
        ).payoff
        for start in (DEFAULT_INVADER_START, REACH_TEST_INVADER)
    ]  # fmt: skip
    assert payoffs == pytest.approx(TABLE[ratio], abs=1e-3)


def test_the_papers_ratio_is_far_from_ne_and_three_within_a_tenth():
    ne = ne_benchmark("optimal")
    assert TABLE[2][0] - ne > 0.3 and abs(TABLE[3][0] - ne) < 0.1
