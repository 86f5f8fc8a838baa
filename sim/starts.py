"""Where games start: the training start region and the lab-like placement error.

Both draw only from the generator they are given, in a fixed order, so a seed fixes a
game's start to the bit on either backend.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from sim.config import GameConfig
from sim.policies import Pose


@dataclass(frozen=True)
class TrainingRegion:
    """Where training games start (paper 6, Fig. 7) [units]; both headings are 0."""

    invader_x: tuple[float, float] = (6.0, 10.0)
    invader_y: tuple[float, float] = (6.0, 15.0)
    guard_x: tuple[float, float] = (0.0, 10.0)
    guard_y: tuple[float, float] = (20.0, 30.0)
    anywhere: bool = False
    """Draw again until the start rules hold (docs/rules.md §1): the boxes may then overlap
    each other and the territory, as the whole-arena region does (:data:`ARENA_REGION`)."""

    def draw(self, rng: np.random.Generator) -> tuple[Pose, Pose]:
        """Uniform random starts: invader x, y, then guard x, y (four ``rng.random()`` draws).

        With :attr:`anywhere`, four more draws each time the pair breaks a start rule.
        """
        while True:
            ix = _uniform(rng, self.invader_x)
            iy = _uniform(rng, self.invader_y)
            gx = _uniform(rng, self.guard_x)
            gy = _uniform(rng, self.guard_y)
            if not self.anywhere or legal_start(ix, iy, gx, gy):
                return Pose(ix, iy, 0.0), Pose(gx, gy, 0.0)


ARENA_REGION = TrainingRegion((0.0, 30.0), (0.0, 30.0), (0.0, 30.0), (0.0, 30.0), anywhere=True)
"""Both players anywhere in the arena under the start rules, headings 0 (``--region arena``)."""
REGIONS: dict[str, TrainingRegion] = {"paper": TrainingRegion(), "arena": ARENA_REGION}
"""Named training regions: the paper's boxes (paper 6, Fig. 7) and the whole arena."""


def legal_start(
    ix: float, iy: float, gx: float, gy: float, config: GameConfig | None = None
) -> bool:
    """Whether positions [units] obey the start rules (docs/rules.md §1, as ``check_starts``)."""
    c = config or GameConfig()
    inside = all(0.0 <= v <= c.arena for v in (ix, iy, gx, gy))
    outside_t = math.hypot(ix - c.territory_x, iy - c.territory_y) > c.territory_radius
    return inside and outside_t and math.hypot(ix - gx, iy - gy) > c.capture_distance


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
