"""Where a robot may start: its chassis box inside the arena's walls.

The game's start rules (docs/rules.md §1) treat the players as points, anywhere in the arena.
A robot is a 0.99 x 0.67 m box (the URDF's chassis): started closer to a wall than half its
extent along that axis, the engine places it through the wall, pushes it out on the first step
and may leave it jammed there. :func:`start_fits` says whether every robot of a start fits;
the robots' league plays only the starts that do (``territory league --backend physics``).
"""

from __future__ import annotations

import functools
import math
from collections.abc import Iterable

from robots.description import RobotDescription, load_description
from sim.core.config import METRES_PER_UNIT, GameConfig
from sim.core.policies import Pose

_packaged_robot = functools.cache(load_description)
"""The packaged robot's description, read once (a league checks hundreds of starts)."""


def chassis_inside(
    pose: Pose, config: GameConfig | None = None, robot: RobotDescription | None = None
) -> bool:
    """Whether a chassis at ``pose`` [units, rad] lies inside the arena's walls, every corner."""
    config = config or GameConfig()
    length, width, _ = (robot or _packaged_robot()).chassis_size
    c, s = abs(math.cos(pose.phi)), abs(math.sin(pose.phi))
    half_x = 0.5 * (length * c + width * s)  # [m]: the rotated box's half extent along x
    half_y = 0.5 * (length * s + width * c)
    side = config.arena * METRES_PER_UNIT
    x, y = pose.x * METRES_PER_UNIT, pose.y * METRES_PER_UNIT
    return half_x <= x <= side - half_x and half_y <= y <= side - half_y


def start_fits(
    poses: Iterable[Pose], config: GameConfig | None = None, robot: RobotDescription | None = None
) -> bool:
    """Whether every robot of a start (its poses [units, rad]) fits inside the walls."""
    robot = robot or _packaged_robot()
    return all(chassis_inside(p, config, robot) for p in poses)
