"""The team backend interface and the ideal kinematic model of the team game (docs/rules.md §6).

A team backend owns the world of an ``N``v``M`` game as :class:`sim.core.backend.Backend` owns the
two-player one: it places every player, advances them one control period from their
turn-rate commands and reports their poses, true and as seen. The team rules and players stay
outside it, so the kinematic model and the robots are exchangeable. An invader that has
finished is held where it is (``playing[i]`` false): it no longer moves.

Pose arrays are ``float64[k, 3]`` rows ``(x [units], y [units], phi [rad])``.
"""

from __future__ import annotations

from typing import NamedTuple, Protocol

import numpy as np

from sim.core.config import GameConfig
from sim.core.kinematics import euler_step


class TeamObservation(NamedTuple):
    """The world after a reset or a step."""

    invaders: np.ndarray
    """True poses of the invaders, ``float64[N, 3]``; the rules use these [units, rad]."""
    guards: np.ndarray
    """True poses of the guards, ``float64[M, 3]`` [units, rad]."""
    seen_invaders: np.ndarray
    """The invaders as the sensors report them; every player sees only these [units, rad]."""
    seen_guards: np.ndarray
    """The guards as the sensors report them [units, rad]."""
    contact: np.ndarray
    """``bool[N]``: invader ``i``'s body touches some guard's (a capture under the touch rule;
    always false on the kinematic model and under the robots' default pass rule)."""


class TeamBackend(Protocol):
    """Advances every player of a team game one control period at a time (``config.dt``)."""

    config: GameConfig
    name: str
    """The backend's name (``kinematic`` or ``physics``)."""

    def reset(self, invaders: np.ndarray, guards: np.ndarray) -> TeamObservation:
        """Start a new game with the players at the given poses [units, rad]."""

    def use_rng(self, rng: np.random.Generator) -> None:
        """Draw every random number of the games to come from ``rng``."""

    def step(
        self, invader_omegas: np.ndarray, guard_omegas: np.ndarray, playing: np.ndarray
    ) -> TeamObservation:
        """Advance one control period with the turn-rate commands [rad/s].

        ``playing`` (``bool[N]``) marks the invaders still in the game; the others are held
        where they are and their commands are ignored.
        """

    def close(self) -> None:
        """Release the backend's resources."""


class KinematicTeamBackend:
    """Every player an ideal unicycle, explicit Euler (paper eq. 2), as in the compiled loop.

    Each step applies :func:`sim.core.kinematics.euler_step` to every invader still playing and
    to every guard, in index order, from the same state: the very arithmetic of
    :func:`sim.team.rules.move_team`, so a game run through this backend gives the same bits.
    """

    name = "kinematic"

    def __init__(self, config: GameConfig | None = None) -> None:
        self.config = config or GameConfig()
        self._inv: np.ndarray | None = None
        self._grd: np.ndarray | None = None

    def reset(self, invaders: np.ndarray, guards: np.ndarray) -> TeamObservation:
        self._inv = np.array(invaders, dtype=np.float64).reshape(-1, 3)
        self._grd = np.array(guards, dtype=np.float64).reshape(-1, 3)
        return self._observation()

    def step(
        self, invader_omegas: np.ndarray, guard_omegas: np.ndarray, playing: np.ndarray
    ) -> TeamObservation:
        if self._inv is None or self._grd is None:
            raise RuntimeError("KinematicTeamBackend.step called before reset")
        c = self.config
        inv, grd = self._inv, self._grd
        for i in range(len(inv)):
            if playing[i]:
                x, y, phi = inv[i]
                inv[i] = euler_step(x, y, phi, c.invader_speed, invader_omegas[i], c.dt, c.arena)
        for g in range(len(grd)):
            x, y, phi = grd[g]
            grd[g] = euler_step(x, y, phi, c.guard_speed, guard_omegas[g], c.dt, c.arena)
        return self._observation()

    def use_rng(self, rng: np.random.Generator) -> None:
        """Nothing to draw: the ideal model is deterministic."""

    def close(self) -> None:
        self._inv = self._grd = None

    def _observation(self) -> TeamObservation:
        inv, grd = self._inv.copy(), self._grd.copy()
        return TeamObservation(inv, grd, inv, grd, np.zeros(len(inv), dtype=bool))
