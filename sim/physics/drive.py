"""The wheel-velocity controller of a skid-steer robot (docs/rules.md §4).

A unicycle command ``(v, omega)`` becomes one wheel speed per side by differential-drive
inverse kinematics with a wheel-separation multiplier ``s`` for skid (Husky's stock controller
uses 1.875); both wheels of a side turn alike. PyBullet's velocity motors track these speeds
under the URDF's torque limit.
"""

from __future__ import annotations

from robots.description import RobotDescription


def wheel_speeds(
    v: float, omega: float, radius: float, track: float, separation: float, limit: float
) -> tuple[float, float]:
    """Left and right wheel speeds ``(w_L, w_R)`` [rad/s] for the command ``(v, omega)``.

    ``w_L = (v - omega s b / 2) / r``, ``w_R = (v + omega s b / 2) / r``; ``v`` [m/s],
    ``omega`` [rad/s], ``radius`` r [m], ``track`` b [m], ``separation`` s [-]. If a wheel
    would exceed ``limit`` [rad/s], both are scaled down together so the path's curvature
    is kept (the commands of this game never need it: 0.42 m/s is well below 1 m/s).
    """
    half = 0.5 * omega * separation * track
    left = (v - half) / radius
    right = (v + half) / radius
    fastest = max(abs(left), abs(right))
    if fastest > limit:
        left *= limit / fastest
        right *= limit / fastest
    return left, right


class WheelDrive:
    """Drives one robot's four wheel joints in PyBullet from unicycle commands.

    Joint indices are looked up once by name. A command equal to the previous one is not sent
    again (the motors keep their targets), and each distinct command's wheel targets are
    computed once: the game only ever uses a handful of ``(v, omega)`` pairs.
    """

    def __init__(
        self,
        pb,
        client: int,
        body: int,
        robot: RobotDescription,
        separation: float,
    ) -> None:
        self._client = client
        self._body = body
        self._robot = robot
        self._separation = separation
        index = {
            pb.getJointInfo(body, j, physicsClientId=client)[1].decode(): j
            for j in range(pb.getNumJoints(body, physicsClientId=client))
        }
        missing = [name for name in robot.wheel_joints if name not in index]
        if missing:
            raise ValueError(f"body {body} has no joints {missing}")
        # Tuples: PyBullet reads them faster than lists (0.3 us of a 1.8 us call).
        self.joints = tuple(index[name] for name in robot.wheel_joints)
        self._n_left = len(robot.left_wheel_joints)
        self._forces = (robot.wheel_effort,) * len(self.joints)
        self._set = pb.setJointMotorControlArray
        self._mode = pb.VELOCITY_CONTROL
        self._targets: dict[tuple[float, float], tuple[float, ...]] = {}
        self._last: tuple[float, float] | None = None

    def restart(self) -> None:
        """Stop the wheels at the start of a game (the world was restored or rebuilt)."""
        self._last = None
        self.command(0.0, 0.0)

    def command(self, v: float, omega: float) -> None:
        """Set the wheel targets for forward speed ``v`` [m/s] and turn rate ``omega`` [rad/s]."""
        key = (v, omega)
        if key == self._last:
            return
        self._last = key
        targets = self._targets.get(key)
        if targets is None:
            targets = self._targets[key] = self.wheel_targets(v, omega)
        self._set(
            self._body,
            self.joints,
            self._mode,
            targetVelocities=targets,
            forces=self._forces,
            physicsClientId=self._client,
        )

    def wheel_targets(self, v: float, omega: float) -> tuple[float, ...]:
        """Target speed of each joint in :attr:`joints` order [rad/s]."""
        r = self._robot
        left, right = wheel_speeds(
            v, omega, r.wheel_radius, r.track, self._separation, r.wheel_velocity
        )
        n = self._n_left
        return (left,) * n + (right,) * (len(self.joints) - n)
