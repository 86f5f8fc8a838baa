"""The physics engines by name: the one place a two-robot backend is chosen by its engine.

``PhysicsParams.engine`` picks :class:`sim.physics.PhysicsBackend` (PyBullet) or
:class:`sim.physics.mujoco.backend.MujocoBackend` (MuJoCo, imported only then).
"""

from __future__ import annotations

import os

import numpy as np

from sim.core.backend import Backend
from sim.core.config import GameConfig
from sim.physics.params import PhysicsParams
from sim.physics.pybullet.backend import PhysicsBackend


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
        from sim.physics.mujoco.backend import MujocoBackend

        return MujocoBackend(config, params, rng=rng, gui=gui, urdf=urdf)
    return PhysicsBackend(config, params, rng=rng, gui=gui, urdf=urdf)
