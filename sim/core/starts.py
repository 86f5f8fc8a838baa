"""Where games start: the training start region and the lab-like placement error.

Both draw only from the generator they are given, in a fixed order, so a seed fixes a
game's start to the bit on either backend.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from sim.core.config import GameConfig
from sim.core.policies import Pose
from sim.util.validate import ConfigError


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

    def draw_team(
        self, rng: np.random.Generator, n: int, m: int, apart: float = 2.0
    ) -> tuple[np.ndarray, np.ndarray]:
        """Uniform random starts of ``n`` invaders and ``m`` guards, headings 0 [units, rad].

        Every invader's x, y in index order, then every guard's (``rng.random()`` each); a
        guard within ``apart`` [units] of some invader is drawn again, so every invader starts
        more than ``apart`` from every guard (the paper's two regions never come that close).
        One of each draws what :meth:`draw` draws. Returns ``float64[n, 3]`` and ``[m, 3]``.
        """
        inv = np.zeros((n, 3))
        grd = np.zeros((m, 3))
        for i in range(n):
            inv[i, 0] = _uniform(rng, self.invader_x)
            inv[i, 1] = _uniform(rng, self.invader_y)
        for g in range(m):
            for _ in range(_MAX_TRIES):
                grd[g, 0] = _uniform(rng, self.guard_x)
                grd[g, 1] = _uniform(rng, self.guard_y)
                gaps = np.hypot(inv[:, 0] - grd[g, 0], inv[:, 1] - grd[g, 1])
                if np.all(gaps > apart):
                    break
            else:
                raise ConfigError(
                    f"region: no guard start more than {apart:g} from every invader after "
                    f"{_MAX_TRIES} draws; widen the guard region"
                )
        return inv, grd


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


_MAX_TRIES = 10_000
"""Draws of one guard's start before a region is judged too crowded [-]."""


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
