"""The physics backend: two Husky-like robots in PyBullet (docs/rules.md §4, docs/physics.md).

- :mod:`sim.physics.params`: :class:`PhysicsParams`, everything physical but the robot.
- :mod:`sim.physics.pybullet.world`: building the PyBullet world; PyBullet plumbing.
- :mod:`sim.physics.pybullet.backend`: :class:`PhysicsBackend`, the game's backend on that world.
- :mod:`sim.physics.pybullet.team`: :class:`PhysicsTeamBackend`, the team game's (``N``v``M``).
- :mod:`sim.physics.drive`: the wheel-velocity controller of a skid-steer robot.
- :mod:`sim.physics.tracker`: the motion-capture stand-in the players see the world through.
- :mod:`sim.physics.calibration`: measuring the yaw rate the drive really reaches.
- :mod:`sim.physics.view`: top-down camera images and GIFs of a game.

PyBullet itself is imported only when a world is built.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from sim.physics.params import (
    DEFAULT_SUBSTEPS,
    DEFAULT_WHEEL_SEPARATION,
    ROBOT_CONTACT,
    UNCALIBRATED_WHEEL_SEPARATION,
    PhysicsParams,
    WetPatch,
    check_patches,
)
from sim.physics.tracker import TrackerParams

if TYPE_CHECKING:
    from sim.physics.pybullet.backend import PhysicsBackend
    from sim.physics.pybullet.team import PhysicsTeamBackend

_BACKENDS = {"PhysicsBackend": "pybullet.backend", "PhysicsTeamBackend": "pybullet.team"}
"""The backends, imported on first use: a command that only reads physics parameters (every
kinematic one) does not load the drive, the world builder and their dependencies."""


def __getattr__(name: str) -> Any:
    if name in _BACKENDS:
        import importlib

        return getattr(importlib.import_module(f"sim.physics.{_BACKENDS[name]}"), name)
    raise AttributeError(f"module 'sim.physics' has no attribute {name!r}")


__all__ = [
    "DEFAULT_SUBSTEPS",
    "DEFAULT_WHEEL_SEPARATION",
    "ROBOT_CONTACT",
    "UNCALIBRATED_WHEEL_SEPARATION",
    "PhysicsBackend",
    "PhysicsParams",
    "PhysicsTeamBackend",
    "TrackerParams",
    "WetPatch",
    "check_patches",
]
