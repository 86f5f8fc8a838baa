"""Drive measurements on the physics robot: the yaw rate it really reaches (docs/rules.md §4).

A skid-steer robot turns slower than differential-drive kinematics say, because its wheels
must slide sideways. :func:`measure_turn` drives one robot in a circle on the arena floor and
reports the yaw rate it settles at; ``scripts/measure/calibrate_drive.py`` scans the
wheel-separation multiplier with it, and the tests check the shipped default.
"""

from __future__ import annotations

import math
import os
from collections.abc import Callable
from dataclasses import dataclass, replace

from robots.description import RobotDescription
from sim.core.config import METRES_PER_UNIT, GameConfig
from sim.physics import PhysicsParams
from sim.physics.drive import WheelDrive
from sim.physics.pybullet.world import (
    build_world,
    heading_from_quaternion,
    import_pybullet,
    quiet_output,
    robot_description,
)

SETTLE_S = 2.0
"""Time left out before the yaw rate is averaged [s] (the start transient)."""
WINDOW_S = 4.0 * math.pi
"""Averaging window [s]: one revolution at 0.5 rad/s, so every heading is covered (Bullet's
friction varies a little with the heading relative to the world axes; see docs/physics.md)."""


@dataclass(frozen=True)
class TurnMeasurement:
    """The yaw rate a robot reached for one constant command."""

    speed: float
    """Commanded forward speed [m/s]."""
    omega: float
    """Commanded turn rate [rad/s]."""
    separation: float
    """Wheel-separation multiplier used [-]."""
    yaw_rate: float
    """Mean yaw rate over the window [rad/s]."""
    forward_speed: float
    """Mean speed of the robot's centre over the window [m/s]."""

    @property
    def error(self) -> float:
        """Relative yaw-rate error ``yaw_rate / omega - 1`` [-]."""
        return self.yaw_rate / self.omega - 1.0


def measure_turn(
    speed: float,
    omega: float,
    separation: float,
    params: PhysicsParams | None = None,
    config: GameConfig | None = None,
    robot: RobotDescription | None = None,
    urdf: str | os.PathLike[str] | None = None,
) -> TurnMeasurement:
    """Drive one robot with the constant command ``(speed [m/s], omega [rad/s])``.

    The robot starts at the arena's centre heading along +x; the other robot is parked in a
    far corner. After :data:`SETTLE_S` the heading change and path length are averaged over
    :data:`WINDOW_S`. ``params`` supplies the floor, substeps and solver settings (its own
    ``wheel_separation`` is replaced by ``separation``).
    """
    config = config or GameConfig()
    params = replace(params or PhysicsParams(), wheel_separation=separation)
    robot = robot or robot_description(urdf)
    if params.engine == "mujoco":
        return _measure_turn_mujoco(speed, omega, params, config, robot)
    pb = import_pybullet()
    with quiet_output():
        client = pb.connect(pb.DIRECT)
    try:
        side = config.arena * METRES_PER_UNIT
        start, parked = (side / 2, side / 2, 0.0), (side - 1, side - 1, 0.0)
        world = build_world(pb, client, config, params, robot, start, parked, visuals=False)
        drive = WheelDrive(pb, client, world.invader, robot, separation)
        WheelDrive(pb, client, world.guard, robot, separation).command(0.0, 0.0)
        drive.command(speed, omega)

        def advance() -> tuple[float, float, tuple[float, ...]]:
            for _ in range(params.substeps):
                pb.stepSimulation(physicsClientId=client)
            (x, y, _), q = pb.getBasePositionAndOrientation(world.invader, physicsClientId=client)
            return x, y, q

        return _averaged_turn(speed, omega, separation, config, advance)
    finally:
        pb.disconnect(physicsClientId=client)


def _measure_turn_mujoco(
    speed: float, omega: float, params: PhysicsParams, config: GameConfig, robot: RobotDescription
) -> TurnMeasurement:
    # measure_turn on the MuJoCo robots: the same start, parking spot, command and window.
    from sim.physics.drive import wheel_speeds
    from sim.physics.mujoco.world import base_pose, build_mujoco_world, import_mujoco

    mj = import_mujoco()
    side = config.arena * METRES_PER_UNIT
    start, parked = (side / 2, side / 2, 0.0), (side - 1, side - 1, 0.0)
    world = build_mujoco_world(config, params, robot, (start, parked))
    data = mj.MjData(world.model)
    left, right = wheel_speeds(
        speed, omega, robot.wheel_radius, robot.track, params.wheel_separation,
        robot.wheel_velocity,
    )  # fmt: skip
    n_left = len(robot.left_wheel_joints)
    for j, a in enumerate(world.actuators[0]):
        data.ctrl[a] = left if j < n_left else right

    def advance() -> tuple[float, float, tuple[float, ...]]:
        mj.mj_step(world.model, data, params.substeps)
        x, y, _, q = base_pose(data.qpos, world.qpos[0])
        return x, y, q

    return _averaged_turn(speed, omega, params.wheel_separation, config, advance)


def _averaged_turn(
    speed: float,
    omega: float,
    separation: float,
    config: GameConfig,
    advance: Callable[[], tuple[float, float, tuple[float, ...]]],
) -> TurnMeasurement:
    # The measurement on either engine: ``advance()`` steps one control period and returns the
    # robot's (x [m], y [m], orientation quaternion); after SETTLE_S, the heading change and
    # path length are averaged over WINDOW_S.
    settle = round(SETTLE_S / config.dt)
    window = round(WINDOW_S / config.dt)
    heading, path, phi0 = 0.0, 0.0, 0.0
    previous = None
    for k in range(settle + window):
        x, y, q = advance()
        heading = heading_from_quaternion(q, heading)
        if previous is not None and k >= settle:
            path += math.hypot(x - previous[0], y - previous[1])
        if k == settle - 1:
            phi0 = heading
        previous = (x, y)
    elapsed = window * config.dt
    return TurnMeasurement(
        speed=speed,
        omega=omega,
        separation=separation,
        yaw_rate=(heading - phi0) / elapsed,
        forward_speed=path / elapsed,
    )
