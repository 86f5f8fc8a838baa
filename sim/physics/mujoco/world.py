"""Building the arena and the robots in MuJoCo, from the same URDF as the PyBullet world.

The robot is the packaged URDF (``robots/urdf/husky.urdf``, or the one given), compiled by
MuJoCo's own URDF parser at load time; no second robot file exists. What MuJoCo's parser does
not read (PyBullet's ``<contact>`` extension: the tyres' friction and compliance, the
chassis' friction) comes from :class:`robots.description.RobotDescription`, which reads it
from the same file. The arena is PyBullet's: a floor, four walls whose inner faces are the
arena's border, wet patches as 1 mm films, the same collision rules (wheels touch only the
ground; a chassis touches the ground and the walls, and another chassis only under the touch
rule).

Where the engines differ, the world is built so that the robots meet the same contacts:

- friction: PyBullet multiplies the two bodies' coefficients, MuJoCo takes the larger; each
  floor, patch and wall geom so carries the product with the robot part it touches
  (``priority`` 1 makes MuJoCo use it), and the friction cone is elliptic, as Bullet's
  radial projection of the friction impulse is;
- tyre compliance: PyBullet's contact stiffness ``k`` [N/m] and damping ``d`` [N s/m] become
  MuJoCo's direct reference ``solref = (-k / m, -d / m)`` [1/s^2, 1/s] with ``m`` the load one
  wheel carries (a quarter of the robot's mass), the same static deflection;
- the wheel motors: PyBullet's velocity motor reaches its target within its torque limit
  each step; MuJoCo's velocity actuator with gain :data:`MOTOR_GAIN` (a 3 ms time constant on
  the 3 kg m^2 wheel, below one physics step), integrated implicitly, under the same limit.

Units: metres, seconds, radians, as the PyBullet world.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from types import ModuleType

import numpy as np

from robots.description import BASE_LINK, RobotDescription
from sim.core.config import METRES_PER_UNIT, GameConfig
from sim.physics.params import PhysicsParams, check_patches
from sim.physics.pybullet.world import (  # the collision groups are the PyBullet world's
    CHASSIS_GROUP,
    COLLISION_MASKS,
    GRAVITY,
    GROUND_GROUP,
    PATCH_THICKNESS,
    WALL_GROUP,
    WALL_HEIGHT,
    WALL_THICKNESS,
    WHEEL_GROUP,
    ground_height,
    quiet_output,
)
from sim.util.validate import ConfigError

MOTOR_GAIN = 1000.0
"""Velocity gain of each wheel's actuator [N m s/rad] (see the module's docstring)."""
WALL_FRICTION = 0.5
"""The walls' own friction coefficient [-] (PyBullet's default for a body, which the PyBullet
walls keep); the chassis' is the URDF's."""

# MuJoCo collides two geoms when either's type bit is in the other's affinity; PyBullet's
# group-and-mask table is symmetric, so the same table gives the same pairs.
_AFFINITY = COLLISION_MASKS
_FREE = "territory_free_base"
"""Name of the floating joint the loader gives the URDF's base link."""
_WHEEL_LINKS = ("front_left_wheel", "rear_left_wheel", "front_right_wheel", "rear_right_wheel")

_MUJOCO: ModuleType | None = None


def import_mujoco() -> ModuleType:
    """Import MuJoCo, or raise a one-line :class:`ConfigError` saying how to install it."""
    global _MUJOCO
    if _MUJOCO is None:
        try:
            import mujoco
        except ImportError:
            raise ConfigError("engine: mujoco is not installed (pip install '.[mujoco]')") from None
        _MUJOCO = mujoco
    return _MUJOCO


@dataclass(frozen=True)
class MujocoWorld:
    """A compiled arena: the model, and where each robot's state and commands live.

    Robots are numbered as the PyBullet worlds number them: the invaders, then the guards.
    """

    model: object
    """The ``mujoco.MjModel``."""
    qpos: tuple[int, ...]
    """Address of each robot's base pose in ``qpos`` (x, y, z, qw, qx, qy, qz)."""
    qvel: tuple[int, ...]
    """Address of each robot's base velocity in ``qvel`` (6 entries)."""
    actuators: tuple[tuple[int, ...], ...]
    """Each robot's wheel actuators, in ``robot.wheel_joints`` order."""
    chassis: tuple[int, ...]
    """Each robot's chassis geom id."""


def build_mujoco_world(
    config: GameConfig,
    params: PhysicsParams,
    robot: RobotDescription,
    poses: tuple[tuple[float, float, float], ...],
) -> MujocoWorld:
    """Compile the arena with one robot at each pose ``(x [m], y [m], phi [rad])``.

    The poses are where the robots stand in the model's reference configuration (the state
    :func:`mujoco.mj_resetData` returns to); a game places them anew.
    """
    mj = import_mujoco()
    check_patches(params, config)
    spec = mj.MjSpec()
    spec.modelname = "territory"
    opt = spec.option
    opt.timestep = config.dt / params.substeps
    opt.gravity = [0.0, 0.0, -GRAVITY]
    opt.integrator = mj.mjtIntegrator.mjINT_IMPLICITFAST
    opt.cone = mj.mjtCone.mjCONE_ELLIPTIC
    opt.iterations = params.solver_iterations
    side = config.arena * METRES_PER_UNIT
    world = spec.worldbody
    tyre_mu = robot.tyre_friction

    def static(geom_type, size, pos, friction: float, group: int) -> None:
        geom = world.add_geom(type=geom_type, size=size, pos=pos)
        geom.friction = [friction, 0.0, 0.0]
        geom.priority = 1
        geom.condim = 3
        geom.contype, geom.conaffinity = group, _AFFINITY[group]

    # The floor plane covers the arena and the walls' feet (MuJoCo's plane size is half sizes).
    static(mj.mjtGeom.mjGEOM_PLANE, [side, side, 0.1], [side / 2, side / 2, 0.0],
           params.floor_friction * tyre_mu, GROUND_GROUP)  # fmt: skip
    t, h = WALL_THICKNESS, WALL_HEIGHT
    long = side + 2 * t
    for cx, cy, hx, hy in (
        (side / 2, -t / 2, long / 2, t / 2),
        (side / 2, side + t / 2, long / 2, t / 2),
        (-t / 2, side / 2, t / 2, side / 2),
        (side + t / 2, side / 2, t / 2, side / 2),
    ):
        static(mj.mjtGeom.mjGEOM_BOX, [hx, hy, h / 2], [cx, cy, h / 2],
               WALL_FRICTION * robot.chassis_friction, WALL_GROUP)  # fmt: skip
    m = METRES_PER_UNIT
    for patch in params.patches:
        half = [(patch.x_max - patch.x_min) * m / 2, (patch.y_max - patch.y_min) * m / 2]
        centre = [(patch.x_min + patch.x_max) * m / 2, (patch.y_min + patch.y_max) * m / 2]
        static(mj.mjtGeom.mjGEOM_BOX, [*half, PATCH_THICKNESS / 2],
               [*centre, PATCH_THICKNESS / 2], patch.friction * tyre_mu, GROUND_GROUP)  # fmt: skip
    source = _floating_urdf(robot.urdf_path)
    load = robot.total_mass / 4.0  # [kg] on one wheel
    solref = None
    if robot.tyre_stiffness > 0.0:
        solref = [-robot.tyre_stiffness / load, -robot.tyre_damping / load]
    chassis_affinity = _AFFINITY[CHASSIS_GROUP] | (
        CHASSIS_GROUP if params.robot_contact == "capture" else 0
    )
    for k, (x, y, phi) in enumerate(poses):
        with quiet_output():  # the parser warns about the wheels' shared collision names
            part = mj.MjSpec.from_string(source)
        frame = world.add_frame()
        frame.pos = [x, y, ground_height(params, (x, y)) + robot.wheel_radius]
        frame.quat = [math.cos(phi / 2), 0.0, 0.0, math.sin(phi / 2)]
        prefix = f"r{k}_"
        frame.attach_body(part.body(BASE_LINK), prefix, "")
        for geom in spec.body(prefix + BASE_LINK).geoms:
            geom.contype, geom.conaffinity = CHASSIS_GROUP, chassis_affinity
            geom.friction = [robot.chassis_friction * robot.chassis_friction, 0.0, 0.0]
            geom.name = f"{prefix}chassis"
        for link in _WHEEL_LINKS:
            for geom in spec.body(prefix + link).geoms:
                geom.contype, geom.conaffinity = WHEEL_GROUP, _AFFINITY[WHEEL_GROUP]
                geom.name = f"{prefix}{link}_tyre"
                if solref is not None:
                    geom.solref = solref
        for joint in robot.wheel_joints:
            actuator = spec.add_actuator(
                name=prefix + joint, target=prefix + joint, trntype=mj.mjtTrn.mjTRN_JOINT
            )
            actuator.set_to_velocity(kv=MOTOR_GAIN)
            actuator.forcelimited = 1
            actuator.forcerange = [-robot.wheel_effort, robot.wheel_effort]
    model = spec.compile()
    n = len(poses)
    joints = [model.joint(f"r{k}_{_FREE}").id for k in range(n)]
    return MujocoWorld(
        model=model,
        qpos=tuple(int(model.jnt_qposadr[j]) for j in joints),
        qvel=tuple(int(model.jnt_dofadr[j]) for j in joints),
        actuators=tuple(
            tuple(model.actuator(f"r{k}_{joint}").id for joint in robot.wheel_joints)
            for k in range(n)
        ),
        chassis=tuple(model.geom(f"r{k}_chassis").id for k in range(n)),
    )


def _floating_urdf(path: str) -> str:
    # MuJoCo fixes a URDF's root link to the world; a massless root joined to the base link by
    # a floating joint gives the robot its free base (the file itself is not changed).
    text = Path(path).read_text()
    start = text.index("<robot")
    head_end = text.index(">", start) + 1
    anchor = (
        '<link name="territory_root"/>'
        f'<joint name="{_FREE}" type="floating"><parent link="territory_root"/>'
        f'<child link="{BASE_LINK}"/></joint>'
    )
    return text[:head_end] + anchor + text[head_end:]


def base_pose(
    qpos: np.ndarray, address: int
) -> tuple[float, float, float, tuple[float, float, float, float]]:
    """``(x [m], y [m], z [m], quaternion (x, y, z, w))`` of a robot's base from ``qpos``."""
    x, y, z, qw, qx, qy, qz = qpos[address : address + 7].tolist()
    return x, y, z, (qx, qy, qz, qw)
