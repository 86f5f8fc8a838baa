"""Where games start: the training start region and the lab-like placement error.

Both draw only from the generator they are given, in a fixed order, so a seed fixes a
game's start to the bit on either backend.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from sim.policies import Pose


@dataclass(frozen=True)
class TrainingRegion:
    """Where training games start (paper 6, Fig. 7) [units]; both headings are 0."""

    invader_x: tuple[float, float] = (6.0, 10.0)
    invader_y: tuple[float, float] = (6.0, 15.0)
    guard_x: tuple[float, float] = (0.0, 10.0)
    guard_y: tuple[float, float] = (20.0, 30.0)

    def draw(self, rng: np.random.Generator) -> tuple[Pose, Pose]:
        """Uniform random starts: invader x, y, then guard x, y (four ``rng.random()`` draws)."""
        ix = _uniform(rng, self.invader_x)
        iy = _uniform(rng, self.invader_y)
        gx = _uniform(rng, self.guard_x)
        gy = _uniform(rng, self.guard_y)
        return Pose(ix, iy, 0.0), Pose(gx, gy, 0.0)


def _uniform(rng: np.random.Generator, bounds: tuple[float, float]) -> float:
    lo, hi = bounds
    return lo + (hi - lo) * rng.random()


def start_jitter(
    rng: np.random.Generator, position: float, heading: float, robots: int = 2
) -> np.ndarray | None:
    """The placement error of the robots' starts, or ``None`` when both deviations are 0.

    ``(x, y, phi)`` of each robot in turn (the invader then the guard; in a team game the
    invaders then the guards, in index order): Gaussian with standard deviation ``position``
    on each coordinate (in the caller's length unit) and ``heading`` [rad], ``3 robots``
    ``standard_normal`` draws in that order, so the first two robots of a team game are placed
    as the two players of a two-player game from the same generator. Robots put down by hand
    on floor marks land a little off.
    """
    if position <= 0.0 and heading <= 0.0:
        return None
    return rng.standard_normal(3 * robots) * np.array([position, position, heading] * robots)
