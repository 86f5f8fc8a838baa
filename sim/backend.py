"""The backend interface and its first implementation, the ideal kinematic model.

A backend owns the world: it places both players, advances them by one control period from
their turn-rate commands, and reports their poses. The game rules (termination, payoff) and
the players stay outside it, so the kinematic model and the physics robots are exchangeable.
"""

from __future__ import annotations

from typing import NamedTuple, Protocol

import numpy as np

from sim.config import ConfigError, GameConfig
from sim.kinematics import euler_step
from sim.policies import GameState, Pose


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

    def close(self) -> None:
        self._state = None


BACKENDS = ("kinematic", "physics")
"""Names of the backends :func:`make_backend` builds."""


def make_backend(
    name: str,
    config: GameConfig | None = None,
    *,
    rng: np.random.Generator | None = None,
    params: object | None = None,
    gui: bool = False,
) -> Backend:
    """Build a backend by name.

    ``kinematic`` ignores ``rng``, ``params`` and ``gui``. ``physics`` needs ``rng`` (start
    jitter, tracker noise) and takes a :class:`sim.physics.PhysicsParams` (default: the
    calibrated lab); PyBullet is imported only then.
    """
    config = config or GameConfig()
    if name == "kinematic":
        return KinematicBackend(config)
    if name == "physics":
        from sim.physics import PhysicsBackend

        if rng is None:
            raise ConfigError("rng: the physics backend needs a numpy.random.Generator")
        return PhysicsBackend(config, params, rng=rng, gui=gui)  # type: ignore[arg-type]
    raise ConfigError(f"backend: must be one of {', '.join(BACKENDS)}, got {name!r}")
