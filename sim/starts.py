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


def start_jitter(rng: np.random.Generator, position: float, heading: float) -> np.ndarray | None:
    """The placement error of both robots' starts, or ``None`` when both deviations are 0.

    ``(x, y, phi)`` of the invader then of the guard: Gaussian with standard deviation
    ``position`` on each coordinate (in the caller's length unit) and ``heading`` [rad], six
    ``standard_normal`` draws. Robots put down by hand on floor marks land a little off.
    """
    if position <= 0.0 and heading <= 0.0:
        return None
    return rng.standard_normal(6) * np.array([position, position, heading] * 2)
