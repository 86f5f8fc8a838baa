"""The physics engines by name: the one place a two-robot backend is chosen by its engine.

``PhysicsParams.engine`` picks :class:`sim.physics.PhysicsBackend` (PyBullet) or
:class:`sim.physics.mujoco_backend.MujocoBackend` (MuJoCo, imported only then).
"""

from __future__ import annotations

import os

import numpy as np

from sim.backend import Backend
from sim.config import GameConfig
from sim.physics.backend import PhysicsBackend
from sim.physics.params import PhysicsParams


def robots_backend(
    config: GameConfig | None = None,
    params: PhysicsParams | None = None,
    *,
    rng: np.random.Generator,
    gui: bool = False,
    urdf: str | os.PathLike[str] | None = None,
) -> Backend:
    """The two robots on the engine ``params.engine`` names (default: PyBullet)."""
    params = params or PhysicsParams()
    if params.engine == "mujoco":
        from sim.physics.mujoco_backend import MujocoBackend

        return MujocoBackend(config, params, rng=rng, gui=gui, urdf=urdf)
    return PhysicsBackend(config, params, rng=rng, gui=gui, urdf=urdf)
