"""Where a robot may start: its chassis inside the walls (sim.physics.placement)."""

from __future__ import annotations

import math

from robots.description import load_description
from sim.core.config import METRES_PER_UNIT, GameConfig
from sim.core.policies import Pose
from sim.physics.placement import chassis_inside, start_fits


def test_a_chassis_fits_by_its_rotated_half_extent():
    length, width, _ = load_description().chassis_size
    side = GameConfig().arena
    half_length, half_width = 0.5 * length / METRES_PER_UNIT, 0.5 * width / METRES_PER_UNIT
    assert chassis_inside(Pose(side / 2, side / 2, 0.0))
    # Facing the wall along x: the half length must fit; turned a quarter, the half width.
    x = half_length - 0.01
    assert not chassis_inside(Pose(x, side / 2, 0.0))
    assert chassis_inside(Pose(x, side / 2, math.pi / 2))
    assert chassis_inside(Pose(half_length + 0.01, side / 2, 0.0))
    assert not chassis_inside(Pose(side / 2, side - half_width + 0.01, 0.0))
    # Diagonal: the box's corner reaches furthest.
    reach = (half_length + half_width) / math.sqrt(2.0)
    assert not chassis_inside(Pose(reach - 0.01, side / 2, math.pi / 4))
    assert chassis_inside(Pose(reach + 0.01, side / 2, math.pi / 4))


def test_a_start_fits_only_if_every_robot_does():
    inside, outside = Pose(5.0, 5.0, 0.0), Pose(29.5, 15.0, 0.0)
    assert start_fits([inside, Pose(5.0, 25.0, 0.0)])
    assert not start_fits([inside, outside])
