"""Building the PyBullet world: floor, walls, wet patches, the territory and the robots.

:func:`build_team_world` builds the arena with any number of invaders and guards (a team
game); :func:`build_world`, the two-player world, is it with one of each, body for body.

Also the small PyBullet plumbing every user of the physics shares: importing PyBullet without
its banner, silencing C-level output, and headings from quaternions.
"""

from __future__ import annotations

import contextlib
import ctypes
import math
import os
import sys
from dataclasses import dataclass
from math import atan2
from types import ModuleType

from robots.description import DescriptionError, RobotDescription, load_description
from sim.core.config import METRES_PER_UNIT, GameConfig
from sim.physics.params import PhysicsParams, WetPatch, check_patches
from sim.util.validate import ConfigError

GRAVITY = 9.81
"""Gravitational acceleration [m/s^2]."""
WALL_HEIGHT = 0.6
"""Height of the arena walls [m] (above the 0.52 m chassis top)."""
WALL_THICKNESS = 0.2
"""Thickness of the arena walls [m]; their inner faces are the arena's border."""
PATCH_THICKNESS = 0.001
"""A wet patch is a 1 mm film on the floor [m]: wheels on it touch only the film."""
INVADER_RGBA = (0.85, 0.12, 0.10, 1.0)
"""Chassis colour of the invader (red)."""
GUARD_RGBA = (0.10, 0.30, 0.90, 1.0)
"""Chassis colour of the guard (blue)."""

# Collision groups, both engines': wheels touch only the ground; chassis touch walls and
# ground, and each other only under the touch rule, so the robots' contact shape is exactly
# the chassis box (the envelope).
GROUND_GROUP, WALL_GROUP, CHASSIS_GROUP, WHEEL_GROUP = 1, 2, 4, 8
COLLISION_MASKS = {
    GROUND_GROUP: CHASSIS_GROUP | WHEEL_GROUP,
    WALL_GROUP: CHASSIS_GROUP,
    CHASSIS_GROUP: GROUND_GROUP | WALL_GROUP,
    WHEEL_GROUP: GROUND_GROUP,
}

_PYBULLET: ModuleType | None = None
_TAU = 2.0 * math.pi
_PI = math.pi


def import_pybullet() -> ModuleType:
    """Import PyBullet once, keeping its "pybullet build time" banner out of the output.

    The banner is printed by C code at import (to standard error in current wheels, to
    standard output in older ones); both descriptors are silenced while the module loads, so
    ``--json`` output stays clean.
    """
    global _PYBULLET
    if _PYBULLET is None:
        with quiet_output():
            import pybullet

        _PYBULLET = pybullet
    return _PYBULLET


@contextlib.contextmanager
def quiet_output():
    """Point file descriptors 1 and 2 at ``/dev/null`` for the duration (C-level prints).

    C's stdio buffer is flushed before the descriptors are restored, so nothing printed
    inside leaks out later. Python exceptions raised inside propagate as usual.
    """
    sys.stdout.flush()
    sys.stderr.flush()
    saved = [os.dup(1), os.dup(2)]
    try:
        with open(os.devnull, "wb") as null:
            os.dup2(null.fileno(), 1)
            os.dup2(null.fileno(), 2)
            try:
                yield
            finally:
                _flush_c_stdio()
    finally:
        os.dup2(saved[0], 1)
        os.dup2(saved[1], 2)
        for fd in saved:
            os.close(fd)


def _flush_c_stdio() -> None:
    try:
        ctypes.CDLL(None).fflush(None)
    except (OSError, AttributeError):
        pass


def robot_description(urdf: str | os.PathLike[str] | None = None) -> RobotDescription:
    """The robot of ``urdf`` (default: the packaged one); a bad file is a :class:`ConfigError`.

    The simulation's users see one kind of configuration error, whichever layer found it.
    """
    try:
        return load_description(urdf)
    except DescriptionError as err:
        raise ConfigError(str(err)) from None


@dataclass(frozen=True)
class World:
    """Body ids of a built world."""

    floor: int
    walls: tuple[int, ...]
    patches: tuple[int, ...]
    invader: int
    guard: int


@dataclass(frozen=True)
class TeamWorld:
    """Body ids of a built team world: the arena's, then each invader's and each guard's."""

    floor: int
    walls: tuple[int, ...]
    patches: tuple[int, ...]
    invaders: tuple[int, ...]
    guards: tuple[int, ...]


def yaw_quaternion(phi: float) -> tuple[float, float, float, float]:
    """Quaternion ``(x, y, z, w)`` of a rotation by ``phi`` [rad] about the vertical."""
    return (0.0, 0.0, math.sin(0.5 * phi), math.cos(0.5 * phi))


def heading_from_quaternion(q: tuple[float, float, float, float], previous: float) -> float:
    """The yaw of ``q = (x, y, z, w)`` [rad], unwrapped to within pi of ``previous`` [rad].

    A continuous heading, as the kinematic model reports: the robot that turned twice round
    reads 4 pi, not 0. Called twice every control step, so it is kept to one expression.
    """
    qx, qy, qz, qw = q
    yaw = atan2(2.0 * (qw * qz + qx * qy), 1.0 - 2.0 * (qy * qy + qz * qz))
    return previous + (yaw - previous + _PI) % _TAU - _PI


def build_world(
    pb: ModuleType,
    client: int,
    config: GameConfig,
    params: PhysicsParams,
    robot: RobotDescription,
    invader: tuple[float, float, float],
    guard: tuple[float, float, float],
    visuals: bool = True,
) -> World:
    """Reset the simulation and build floor, walls, patches and both robots.

    ``invader``/``guard`` are start poses ``(x [m], y [m], phi [rad])``. The robots stand on
    their wheels (base at axle height), motors idle. ``visuals=False`` leaves out every
    visual shape (a headless game needs none; the robots' URDF visuals were a third of a
    rebuild's time); the bodies and so the physics are the same either way.
    """
    team = build_team_world(pb, client, config, params, robot, (invader,), (guard,), visuals)
    return World(
        floor=team.floor,
        walls=team.walls,
        patches=team.patches,
        invader=team.invaders[0],
        guard=team.guards[0],
    )


def build_team_world(
    pb: ModuleType,
    client: int,
    config: GameConfig,
    params: PhysicsParams,
    robot: RobotDescription,
    invaders: tuple[tuple[float, float, float], ...],
    guards: tuple[tuple[float, float, float], ...],
    visuals: bool = True,
) -> TeamWorld:
    """Reset the simulation and build floor, walls, patches and every robot.

    ``invaders``/``guards`` are start poses ``(x [m], y [m], phi [rad])``; the bodies are made
    in that order, the invaders (red) then the guards (blue), after the arena, as
    :func:`build_world` makes its two. Every chassis collides with the floor and the walls,
    and with every other chassis only under the touch rule (``robot_contact = "capture"``).
    ``visuals`` as for :func:`build_world`.
    """
    cid = {"physicsClientId": client}
    pb.resetSimulation(**cid)
    pb.setGravity(0.0, 0.0, -GRAVITY, **cid)
    pb.setPhysicsEngineParameter(
        fixedTimeStep=config.dt / params.substeps,
        numSubSteps=0,
        numSolverIterations=params.solver_iterations,
        deterministicOverlappingPairs=1,
        **cid,
    )
    side = config.arena * METRES_PER_UNIT

    def visual(shape: int, **kwargs) -> int:
        return pb.createVisualShape(shape, **kwargs, **cid) if visuals else -1

    floor = _static_body(
        pb,
        client,
        pb.createCollisionShape(pb.GEOM_PLANE, **cid),
        visual(
            pb.GEOM_BOX,
            halfExtents=[side / 2, side / 2, 0.005],
            rgbaColor=[0.82, 0.82, 0.80, 1.0],
            visualFramePosition=[side / 2, side / 2, -0.005],
        ),
        (0.0, 0.0, 0.0),
        GROUND_GROUP,
    )
    pb.changeDynamics(floor, -1, lateralFriction=params.floor_friction, **cid)
    walls = (_walls(pb, client, side, visuals),)
    check_patches(params, config)
    patches = tuple(_patch(pb, client, patch, visual) for patch in params.patches)
    _territory_marker(pb, client, config, visual)
    return TeamWorld(
        floor=floor,
        walls=walls,
        patches=patches,
        invaders=tuple(
            _robot(pb, client, robot, pose, params, INVADER_RGBA, visuals) for pose in invaders
        ),
        guards=tuple(
            _robot(pb, client, robot, pose, params, GUARD_RGBA, visuals) for pose in guards
        ),
    )


def chassis_mask(params: PhysicsParams) -> int:
    """The collision mask of a playing chassis: floor and walls, other chassis by the rule."""
    return COLLISION_MASKS[CHASSIS_GROUP] | (
        CHASSIS_GROUP if params.robot_contact == "capture" else 0
    )


def ground_height(params: PhysicsParams, pose) -> float:
    """Height of the floor's surface under a robot's centre ``pose[:2]`` [m] (a patch's film)."""
    x, y = pose[0] / METRES_PER_UNIT, pose[1] / METRES_PER_UNIT
    for p in params.patches:
        if p.x_min <= x <= p.x_max and p.y_min <= y <= p.y_max:
            return PATCH_THICKNESS
    return 0.0


def _static_body(pb, client, collision, visual, position, group) -> int:
    body = pb.createMultiBody(
        baseMass=0.0,
        baseCollisionShapeIndex=collision,
        baseVisualShapeIndex=visual,
        basePosition=list(position),
        physicsClientId=client,
    )
    if collision >= 0:
        pb.setCollisionFilterGroupMask(
            body, -1, group, COLLISION_MASKS[group], physicsClientId=client
        )
    return body


def _walls(pb, client, side: float, visuals: bool) -> int:
    # One static body of four boxes (one compound shape): a rebuild creates one body, not four.
    t, h = WALL_THICKNESS, WALL_HEIGHT
    long = side + 2 * t
    # (centre x, centre y, half x, half y): inner faces at 0 and side.
    boxes = (
        (side / 2, -t / 2, long / 2, t / 2),
        (side / 2, side + t / 2, long / 2, t / 2),
        (-t / 2, side / 2, t / 2, side / 2),
        (side + t / 2, side / 2, t / 2, side / 2),
    )
    halves = [[hx, hy, h / 2] for _, _, hx, hy in boxes]
    centres = [[cx, cy, 0.0] for cx, cy, _, _ in boxes]
    collision = pb.createCollisionShapeArray(
        [pb.GEOM_BOX] * 4,
        halfExtents=halves,
        collisionFramePositions=centres,
        physicsClientId=client,
    )
    look = -1
    if visuals:
        look = pb.createVisualShapeArray(
            [pb.GEOM_BOX] * 4,
            halfExtents=halves,
            visualFramePositions=centres,
            rgbaColors=[[0.35, 0.35, 0.38, 1.0]] * 4,
            physicsClientId=client,
        )
    return _static_body(pb, client, collision, look, (0.0, 0.0, h / 2), WALL_GROUP)


def _patch(pb, client, patch: WetPatch, visual) -> int:
    m = METRES_PER_UNIT
    half = [(patch.x_max - patch.x_min) * m / 2, (patch.y_max - patch.y_min) * m / 2]
    half.append(PATCH_THICKNESS / 2)
    body = _static_body(
        pb,
        client,
        pb.createCollisionShape(pb.GEOM_BOX, halfExtents=half, physicsClientId=client),
        visual(pb.GEOM_BOX, halfExtents=half, rgbaColor=[0.45, 0.65, 0.95, 1.0]),
        ((patch.x_min + patch.x_max) * m / 2, (patch.y_min + patch.y_max) * m / 2, half[2]),
        GROUND_GROUP,
    )
    pb.changeDynamics(body, -1, lateralFriction=patch.friction, physicsClientId=client)
    return body


def _territory_marker(pb, client, config: GameConfig, visual) -> int:
    # Visual only (no collision shape): the territory drawn on the floor. The body is made
    # even without visuals, so both kinds of world number their bodies alike.
    m = METRES_PER_UNIT
    look = visual(
        pb.GEOM_CYLINDER,
        radius=config.territory_radius * m,
        length=0.002,
        rgbaColor=[0.20, 0.70, 0.25, 1.0],
    )
    return _static_body(
        pb, client, -1, look, (config.territory_x * m, config.territory_y * m, 0.003), GROUND_GROUP
    )


def _robot(
    pb, client, robot: RobotDescription, pose, params: PhysicsParams, rgba, visuals: bool = True
) -> int:
    x, y, phi = pose
    ground = ground_height(params, pose)
    cid = {"physicsClientId": client}
    looks = pb.URDF_ENABLE_CACHED_GRAPHICS_SHAPES if visuals else pb.URDF_IGNORE_VISUAL_SHAPES
    body = pb.loadURDF(
        robot.urdf_path,
        basePosition=[x, y, ground + robot.wheel_radius],
        baseOrientation=yaw_quaternion(phi),
        flags=pb.URDF_USE_INERTIA_FROM_FILE | looks,
        **cid,
    )
    # PyBullet damps every body by default; a robot on wheels has no such drag.
    pb.changeDynamics(body, -1, linearDamping=0.0, angularDamping=0.0, **cid)
    pb.setCollisionFilterGroupMask(body, -1, CHASSIS_GROUP, chassis_mask(params), **cid)
    for j in range(pb.getNumJoints(body, **cid)):
        pb.changeDynamics(body, j, linearDamping=0.0, angularDamping=0.0, **cid)
        pb.setCollisionFilterGroupMask(body, j, WHEEL_GROUP, COLLISION_MASKS[WHEEL_GROUP], **cid)
    if visuals:
        # Colour only the chassis box (visual 0 of the base), not the heading stripe on it.
        pb.changeVisualShape(body, -1, shapeIndex=0, rgbaColor=list(rgba), **cid)
    return body
