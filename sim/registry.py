"""The backends by name: the one place a backend is built.

``kinematic`` is the ideal model (:class:`sim.core.backend.KinematicBackend`); ``physics`` the two
robots in PyBullet (:class:`sim.physics.PhysicsBackend`; PyBullet itself is imported only
when one is built) or, with ``PhysicsParams(engine="mujoco")``, in MuJoCo
(:mod:`sim.physics.engines`). :func:`make_team_backend` builds the team game's backends the same way
(:class:`sim.team.backend.KinematicTeamBackend`,
:class:`sim.physics.pybullet.team.PhysicsTeamBackend`).
"""

from __future__ import annotations

import numpy as np

from sim.core.backend import Backend, JitteredKinematicBackend, KinematicBackend
from sim.core.config import METRES_PER_UNIT, GameConfig
from sim.physics.params import PhysicsParams
from sim.team.backend import KinematicTeamBackend, TeamBackend
from sim.team.rules import parse_teams
from sim.util.validate import ConfigError, check_choice

BACKENDS = ("kinematic", "physics")
"""Names of the backends :func:`make_backend` builds."""


def make_backend(
    name: str,
    config: GameConfig | None = None,
    *,
    rng: np.random.Generator | None = None,
    params: PhysicsParams | None = None,
    gui: bool = False,
    start_jitter: bool = False,
) -> Backend:
    """Build a backend by name.

    ``physics`` needs ``rng`` (start jitter, tracker noise) and takes ``params`` (default: the
    calibrated lab); PyBullet is imported only then. ``kinematic`` ignores ``gui`` and, unless
    ``start_jitter``, ``rng`` and ``params``; with ``start_jitter`` it adds the start placement
    error of ``params`` (converted to units), drawn from ``rng``, as the physics backend does.
    """
    config = config or GameConfig()
    check_choice("backend", name, BACKENDS)
    if name == "kinematic" and not start_jitter:
        return KinematicBackend(config)
    if rng is None:
        raise ConfigError(f"rng: the {name} backend needs a numpy.random.Generator")
    params = params or PhysicsParams()
    if name == "kinematic":
        return JitteredKinematicBackend(
            config,
            params.start_position_jitter / METRES_PER_UNIT,
            params.start_heading_jitter,
            rng,
        )
    from sim.physics.engines import robots_backend  # the robots' modules: only when built

    return robots_backend(config, params, rng=rng, gui=gui)


def make_team_backend(
    name: str,
    config: GameConfig | None = None,
    teams: str | tuple[int, int] = "1v1",
    *,
    rng: np.random.Generator | None = None,
    params: PhysicsParams | None = None,
    gui: bool = False,
) -> TeamBackend:
    """Build a team game's backend by name, for ``teams`` (``"NvM"`` or ``(N, M)``).

    ``kinematic`` is the ideal model (it ignores ``rng``, ``params`` and ``gui``); ``physics``
    the ``N + M`` robots in PyBullet, which needs ``rng`` (start jitter, tracker noise) and
    takes ``params`` (default: the calibrated lab); PyBullet is imported only then.
    """
    config = config or GameConfig()
    check_choice("backend", name, BACKENDS)
    n, m = parse_teams(teams if isinstance(teams, str) else f"{teams[0]}v{teams[1]}")
    if name == "kinematic":
        return KinematicTeamBackend(config)
    if rng is None:
        raise ConfigError(f"rng: the {name} team backend needs a numpy.random.Generator")
    from sim.physics.pybullet.team import PhysicsTeamBackend

    return PhysicsTeamBackend(config, params or PhysicsParams(), teams=(n, m), rng=rng, gui=gui)


def jittered_model(rng: np.random.Generator) -> Backend:
    """The kinematic model with the robots' default start placement error, drawn from ``rng``.

    Drawn as the physics backend draws it: game ``k`` of an evaluation sees the same jitter
    on this model as on the robots, so robots minus model is the gap the physics alone adds.
    """
    return make_backend("kinematic", rng=rng, start_jitter=True)
