"""The backend interface and the ideal kinematic model (:mod:`sim.registry`: any by name).

A backend owns the world: it places both players, advances them by one control period from
their turn-rate commands, and reports their poses. The game rules (termination, payoff) and
the players stay outside it, so the kinematic model and the physics robots are exchangeable.
"""

from __future__ import annotations

from typing import NamedTuple, Protocol

import numpy as np

from sim.core.config import GameConfig
from sim.core.kinematics import euler_step
from sim.core.policies import GameState, Pose
from sim.core.starts import start_jitter


class Observation(NamedTuple):
    """The world after a reset or a step (a NamedTuple: built every control step, cheaply)."""

    truth: GameState
    """True poses; the rules (capture, reaching, payoff) use these [units, rad]."""
    seen: GameState
    """Poses as the players' sensors report them; every policy sees only these."""
    contact: bool = False
    """The robot bodies touch (counts as capture)."""


class Backend(Protocol):
    """Advances both players one control period at a time (``config.dt``)."""

    config: GameConfig
    name: str
    """The backend's name (one of :data:`BACKENDS`)."""

    def reset(self, invader: Pose, guard: Pose) -> Observation:
        """Start a new game with the players at the given poses [units, rad]."""

    def use_rng(self, rng: np.random.Generator) -> None:
        """Draw every random number of the games to come from ``rng``."""

    def step(self, invader_omega: float, guard_omega: float) -> Observation:
        """Advance one control period with the given turn-rate commands [rad/s]."""

    def chassis(self) -> tuple[tuple[float, float], tuple[float, float]] | None:
        """Each body's ``(tilt from upright [rad], centre height [m])``, or ``None`` (no bodies)."""

    def close(self) -> None:
        """Release the backend's resources."""


class KinematicBackend:
    """Both players as ideal unicycles, explicit Euler (paper eq. 2, docs/rules.md §1)."""

    name = "kinematic"

    def __init__(self, config: GameConfig | None = None) -> None:
        self.config = config or GameConfig()
        self._state: GameState | None = None

    def reset(self, invader: Pose, guard: Pose) -> Observation:
        self._state = GameState(Pose(*invader), Pose(*guard))
        return Observation(self._state, self._state)

    def step(self, invader_omega: float, guard_omega: float) -> Observation:
        if self._state is None:
            raise RuntimeError("KinematicBackend.step called before reset")
        c = self.config
        i, g = self._state
        new_i = Pose(*euler_step(i.x, i.y, i.phi, c.invader_speed, invader_omega, c.dt, c.arena))
        new_g = Pose(*euler_step(g.x, g.y, g.phi, c.guard_speed, guard_omega, c.dt, c.arena))
        self._state = GameState(new_i, new_g)
        return Observation(self._state, self._state)

    def use_rng(self, rng: np.random.Generator) -> None:
        """Nothing to draw: the ideal model is deterministic."""

    def chassis(self) -> None:
        """Ideal unicycles have no bodies to tip over."""
        return None

    def close(self) -> None:
        self._state = None


class JitteredKinematicBackend(KinematicBackend):
    """The kinematic model with the lab's start placement error (as the physics backend has).

    ``reset`` adds Gaussian noise to the start poses: ``position_jitter`` [units] on each
    coordinate and ``heading_jitter`` [rad] on each heading, drawn from ``rng`` by
    :func:`sim.core.starts.start_jitter`, as the physics backend draws it (no draw when both are 0).
    """

    def __init__(
        self,
        config: GameConfig,
        position_jitter: float,
        heading_jitter: float,
        rng: np.random.Generator,
    ) -> None:
        super().__init__(config)
        self._jitter = (position_jitter, heading_jitter)
        self.rng = rng

    def use_rng(self, rng: np.random.Generator) -> None:
        """Draw the start jitter from ``rng`` from the next game on."""
        self.rng = rng

    def reset(self, invader: Pose, guard: Pose) -> Observation:
        start = np.array([*invader, *guard], dtype=np.float64)
        noise = start_jitter(self.rng, *self._jitter)
        if noise is not None:
            start = start + noise
        ix, iy, iphi, gx, gy, gphi = (float(v) for v in start)
        return super().reset(Pose(ix, iy, iphi), Pose(gx, gy, gphi))
