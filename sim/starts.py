"""Where games start: the training start region and the lab-like placement error.

Both draw only from the generator they are given, in a fixed order, so a seed fixes a
game's start to the bit on either backend.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from sim.policies import Pose
from sim.validate import ConfigError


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


_MAX_TRIES = 10_000
"""Draws of one guard's start before a region is judged too crowded [-]."""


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
