"""The physics backend: two Husky-like robots in PyBullet (docs/rules.md §4, paper 7).

:class:`PhysicsBackend` implements :class:`sim.backend.Backend`. The world is built once, from
scratch (``resetSimulation``), with the robots parked, and saved (``saveState``); each game
restores that snapshot and places the robots at their start poses. A game so depends only on
its start poses, its commands and the generator: same seed, same payoff, to the bit, whatever
games came before (a restored world and a freshly built one give the same bits; the tests
compare them). The world is an 8.3 m square floor with
walls, optional low-traction ("wet") patches and two robots from the URDF. Each control period
(``config.dt``) the wheel-velocity controllers (:mod:`sim.drive`) turn both players' commands
into wheel speeds, PyBullet takes ``params.substeps`` fixed steps, and the tracker
(:mod:`sim.tracker`) samples both poses: the players see only the tracker, the rules see the
truth. By default the two chassis pass through each other and capture is the referee's
centre-distance rule alone (``PhysicsParams.robot_contact = "pass"``); under the touch rule
(``"capture"``) they collide and a touch also counts as capture.

Units: the interface is in game units and radians, like every backend; inside, metres
(``METRES_PER_UNIT``). The robot's figures come from its URDF; everything else physical is in
:class:`PhysicsParams`.
"""

from __future__ import annotations

import contextlib
import ctypes
import math
import os
import sys
import time
from dataclasses import dataclass, field, fields
from math import atan2
from types import ModuleType

import numpy as np

from robots.description import RobotDescription, load_description
from sim.backend import Observation
from sim.config import METRES_PER_UNIT, ConfigError, GameConfig, is_number
from sim.drive import WheelDrive
from sim.policies import GameState, Pose
from sim.tracker import Tracker, TrackerParams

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

# Collision groups: wheels touch only the ground; chassis touch walls and ground, and each
# other only under the touch rule, so the robots' contact shape is exactly the chassis box
# (the envelope).
_GROUND, _WALL, _CHASSIS, _WHEEL = 1, 2, 4, 8
_MASKS = {
    _GROUND: _CHASSIS | _WHEEL,
    _WALL: _CHASSIS,
    _CHASSIS: _GROUND | _WALL,
    _WHEEL: _GROUND,
}

ROBOT_CONTACT = ("pass", "capture")
"""How the two robots' chassis meet: ``pass`` (they pass through each other; capture is the
centre-distance rule alone, the default) or ``capture`` (they collide, and a touch is capture)."""

CONTACT_MARGIN = 0.05
"""Slack added to the robots' bounding-circle distance before contact is queried [m]."""

DEFAULT_SUBSTEPS = 2
"""Physics steps per 10 ms control period (200 Hz); see docs/physics.md for the measurement."""
DEFAULT_WHEEL_SEPARATION = 1.99
"""Calibrated wheel-separation multiplier ``s`` [-]; see ``scripts/calibrate_drive.py``."""
UNCALIBRATED_WHEEL_SEPARATION = 1.0
"""``s = 1``: plain differential-drive kinematics, no allowance for skid."""


@dataclass(frozen=True)
class WetPatch:
    """A rectangle of the floor with its own (low) friction, in game coordinates."""

    x_min: float
    """Left edge [units]."""
    y_min: float
    """Bottom edge [units]."""
    x_max: float
    """Right edge [units]."""
    y_max: float
    """Top edge [units]."""
    friction: float = 0.2
    """Tyre-floor friction coefficient on the patch [-] (wet painted concrete: 0.2-0.4)."""

    def __post_init__(self) -> None:
        for name in ("x_min", "y_min", "x_max", "y_max"):
            if not math.isfinite(getattr(self, name)):
                raise ConfigError(f"patch.{name}: must be finite, got {getattr(self, name)!r}")
        if not (self.x_min < self.x_max and self.y_min < self.y_max):
            raise ConfigError(
                f"patch: needs x_min < x_max and y_min < y_max, got "
                f"({self.x_min}, {self.y_min}, {self.x_max}, {self.y_max})"
            )
        _check_friction("patch.friction", self.friction)


@dataclass(frozen=True)
class PhysicsParams:
    """Everything physical that is not the robot (which is its URDF)."""

    floor_friction: float = 0.8
    """Tyre-floor friction coefficient [-]: rubber on dry sealed concrete or lino, 0.6-0.9."""
    patches: tuple[WetPatch, ...] = ()
    """Low-traction patches on the floor; they must lie inside the arena."""
    substeps: int = DEFAULT_SUBSTEPS
    """Physics steps per control period [-], in [1, 100]."""
    wheel_separation: float = DEFAULT_WHEEL_SEPARATION
    """Wheel-separation multiplier ``s`` of the drive [-], in (0, 10]; 1 = uncalibrated."""
    tracker: TrackerParams = field(default_factory=TrackerParams)
    """Motion-capture noise and latency."""
    start_position_jitter: float = 0.02
    """Standard deviation of each start coordinate's placement error [m] (robots placed by hand
    on floor marks: about 2 cm)."""
    start_heading_jitter: float = 0.02
    """Standard deviation of the start heading's placement error [rad] (about 1 degree)."""
    solver_iterations: int = 10
    """Constraint-solver iterations per physics step [-], in [1, 1000]; see docs/physics.md."""
    robot_contact: str = "pass"
    """``pass``: the chassis pass through each other and capture is the referee's rule alone,
    true centres within the capture distance (the lab's rule; two Husky envelopes touch while
    their centres are still 2.4-3.6 units apart, so colliding bodies would end every game
    early). ``capture``: the chassis collide and a touch also counts as capture."""

    def __post_init__(self) -> None:
        _check_friction("floor_friction", self.floor_friction)
        if not isinstance(self.patches, tuple) or not all(
            isinstance(p, WetPatch) for p in self.patches
        ):
            raise ConfigError("patches: must be a tuple of WetPatch")
        _check_int("substeps", self.substeps, 1, 100)
        _check_int("solver_iterations", self.solver_iterations, 1, 1000)
        if self.robot_contact not in ROBOT_CONTACT:
            raise ConfigError(
                f"robot_contact: must be one of {', '.join(ROBOT_CONTACT)}, "
                f"got {self.robot_contact!r}"
            )
        if not (is_number(self.wheel_separation) and 0.0 < self.wheel_separation <= 10.0):
            raise ConfigError(
                f"wheel_separation: must lie in (0, 10], got {self.wheel_separation!r}"
            )
        if not isinstance(self.tracker, TrackerParams):
            raise ConfigError("tracker: must be a TrackerParams")
        for name in ("start_position_jitter", "start_heading_jitter"):
            value = getattr(self, name)
            if not (is_number(value) and value >= 0.0):
                raise ConfigError(f"{name}: must be a finite number >= 0, got {value!r}")

    @classmethod
    def from_dict(cls, data: dict, where: str = "physics") -> PhysicsParams:
        """Inverse of ``dataclasses.asdict``; unknown keys are refused by name."""
        d = dict(data)
        _known(cls, d, where)
        if "tracker" in d:
            _known(TrackerParams, d["tracker"], f"{where}.tracker")
            d["tracker"] = TrackerParams(**d["tracker"])
        if "patches" in d:
            for patch in d["patches"]:
                _known(WetPatch, patch, f"{where}.patches")
            d["patches"] = tuple(WetPatch(**patch) for patch in d["patches"])
        return cls(**d)

    @classmethod
    def ideal(cls, **changes) -> PhysicsParams:
        """No tracker noise or latency and no start jitter (for comparisons and tests)."""
        base = {
            "tracker": TrackerParams(position_noise=0.0, heading_noise=0.0, latency=0),
            "start_position_jitter": 0.0,
            "start_heading_jitter": 0.0,
        }
        return cls(**{**base, **changes})


def _known(cls, data: dict, where: str) -> None:
    if not isinstance(data, dict):
        raise ConfigError(f"{where}: must be a table of settings, got {data!r}")
    unknown = sorted(set(data) - {f.name for f in fields(cls)})
    if unknown:
        raise ConfigError(f"{where}: unknown setting(s) {', '.join(unknown)}")


def _check_friction(name: str, value) -> None:
    # Bullet clamps a combined coefficient to 10.
    if not (is_number(value) and 0.0 <= value <= 10.0):
        raise ConfigError(f"{name}: friction coefficient must lie in [0, 10], got {value!r}")


def _check_int(name: str, value, low: int, high: int) -> None:
    if not isinstance(value, int) or isinstance(value, bool) or not low <= value <= high:
        raise ConfigError(f"{name}: must be an integer in [{low}, {high}], got {value!r}")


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


@dataclass(frozen=True)
class World:
    """Body ids of a built world."""

    floor: int
    walls: tuple[int, ...]
    patches: tuple[int, ...]
    invader: int
    guard: int


def yaw_quaternion(phi: float) -> tuple[float, float, float, float]:
    """Quaternion ``(x, y, z, w)`` of a rotation by ``phi`` [rad] about the vertical."""
    return (0.0, 0.0, math.sin(0.5 * phi), math.cos(0.5 * phi))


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
        _GROUND,
    )
    pb.changeDynamics(floor, -1, lateralFriction=params.floor_friction, **cid)
    walls = (_walls(pb, client, side, visuals),)
    check_patches(params, config)
    patches = tuple(_patch(pb, client, patch, visual) for patch in params.patches)
    _territory_marker(pb, client, config, visual)
    return World(
        floor=floor,
        walls=walls,
        patches=patches,
        invader=_robot(pb, client, robot, invader, params, INVADER_RGBA, visuals),
        guard=_robot(pb, client, robot, guard, params, GUARD_RGBA, visuals),
    )


def _ground(params: PhysicsParams, pose) -> float:
    # Height of the floor's surface under a robot's centre [m]: a patch's film lifts it.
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
        pb.setCollisionFilterGroupMask(body, -1, group, _MASKS[group], physicsClientId=client)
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
    return _static_body(pb, client, collision, look, (0.0, 0.0, h / 2), _WALL)


def check_patches(params: PhysicsParams, config: GameConfig) -> None:
    """Raise :class:`ConfigError` unless every wet patch lies inside the arena."""
    a = config.arena
    for patch in params.patches:
        if not (
            0.0 <= patch.x_min and patch.x_max <= a and 0.0 <= patch.y_min and patch.y_max <= a
        ):
            raise ConfigError(f"patch: {patch} must lie inside the arena [0, {a:g}]^2 units")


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
        _GROUND,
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
        pb, client, -1, look, (config.territory_x * m, config.territory_y * m, 0.003), _GROUND
    )


def _robot(
    pb, client, robot: RobotDescription, pose, params: PhysicsParams, rgba, visuals: bool = True
) -> int:
    x, y, phi = pose
    ground = _ground(params, pose)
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
    chassis_mask = _MASKS[_CHASSIS] | (_CHASSIS if params.robot_contact == "capture" else 0)
    pb.setCollisionFilterGroupMask(body, -1, _CHASSIS, chassis_mask, **cid)
    for j in range(pb.getNumJoints(body, **cid)):
        pb.changeDynamics(body, j, linearDamping=0.0, angularDamping=0.0, **cid)
        pb.setCollisionFilterGroupMask(body, j, _WHEEL, _MASKS[_WHEEL], **cid)
    if visuals:
        # Colour only the chassis box (visual 0 of the base), not the heading stripe on it.
        pb.changeVisualShape(body, -1, shapeIndex=0, rgbaColor=list(rgba), **cid)
    return body


_PARK = ((1.0, 1.0, 0.0), (3.0, 1.0, 0.0))
"""Where the robots stand when the world is built, before a game places them [m, m, rad]."""


class PhysicsBackend:
    """Two robots in PyBullet behind the :class:`sim.backend.Backend` interface.

    ``rng`` supplies every random number (start jitter, tracker noise). ``gui=True`` opens
    PyBullet's window and paces the game to real time. ``urdf`` replaces the packaged robot.
    ``rebuild=True`` builds the world from scratch for every game instead of restoring the
    snapshot: the same bits, 6 ms slower a game (for checking exactly that).
    """

    name = "physics"

    def __init__(
        self,
        config: GameConfig | None = None,
        params: PhysicsParams | None = None,
        *,
        rng: np.random.Generator,
        gui: bool = False,
        urdf: str | os.PathLike[str] | None = None,
        rebuild: bool = False,
    ) -> None:
        self.config = config or GameConfig()
        self.params = params or PhysicsParams()
        if not isinstance(rng, np.random.Generator):
            raise TypeError("rng: must be a numpy.random.Generator")
        check_patches(self.params, self.config)
        self.robot = load_description(urdf)
        self.rng = rng
        self.gui = gui
        self.pb = import_pybullet()
        with quiet_output():
            self.client = self.pb.connect(self.pb.GUI if gui else self.pb.DIRECT)
        if self.client < 0:
            raise RuntimeError("PyBullet: could not connect (GUI needs a display)")
        self.world: World | None = None
        self.rebuild = rebuild
        self._snapshot = -1  # PyBullet state id of the freshly built world, -1: none yet
        self.tracker = Tracker(self.params.tracker, rng)
        m = METRES_PER_UNIT
        self.speeds = (self.config.invader_speed * m, self.config.guard_speed * m)
        """Forward speeds of the invader and the guard [m/s]."""
        self.drives: tuple[WheelDrive, WheelDrive] | None = None
        """Wheel controllers of the invader and the guard (set by :meth:`reset`)."""
        self._substeps = range(self.params.substeps)
        self._step_simulation = self.pb.stepSimulation
        self._base_pose = self.pb.getBasePositionAndOrientation
        self._bodies = (-1, -1)
        self._phi = (0.0, 0.0)
        length, width, _ = self.robot.chassis_size
        reach = 2.0 * math.hypot(length / 2, width / 2) + CONTACT_MARGIN
        # Under the pass rule no contact query ever runs: a negative range is never reached.
        touch = self.params.robot_contact == "capture"
        self._contact_range_sq = reach * reach if touch else -1.0
        self._wall_clock = 0.0

    # -- Backend interface -------------------------------------------------------------------

    def reset(self, invader: Pose, guard: Pose) -> Observation:
        """Start a game: the robots at the given poses [units, rad] (plus jitter), at rest."""
        m, p = METRES_PER_UNIT, self.params
        start = np.array(
            [invader[0] * m, invader[1] * m, invader[2], guard[0] * m, guard[1] * m, guard[2]]
        )
        if p.start_position_jitter > 0.0 or p.start_heading_jitter > 0.0:
            sigma = [p.start_position_jitter, p.start_position_jitter, p.start_heading_jitter] * 2
            start = start + self.rng.standard_normal(6) * np.array(sigma)
        ix, iy, iphi, gx, gy, gphi = (float(v) for v in start)
        if self.world is None or self.rebuild:
            self._build()
        else:
            self.pb.restoreState(self._snapshot, physicsClientId=self.client)
        self._place(self.world.invader, ix, iy, iphi)
        self._place(self.world.guard, gx, gy, gphi)
        for drive in self.drives:
            drive.restart()
        self._phi = (iphi, gphi)
        self._bodies = (self.world.invader, self.world.guard)
        truth = (ix, iy, iphi, gx, gy, gphi)
        self._wall_clock = time.perf_counter()
        return Observation(_state(truth), _state(self.tracker.reset(truth)), False)

    def step(self, invader_omega: float, guard_omega: float) -> Observation:
        """Advance one control period with the turn-rate commands [rad/s]."""
        drives = self.drives
        if drives is None:
            raise RuntimeError("PhysicsBackend.step called before reset")
        # The hot path (scripts/bench_physics.py): locals, one PyBullet call per quantity.
        v_i, v_g = self.speeds
        drives[0].command(v_i, invader_omega)
        drives[1].command(v_g, guard_omega)
        cid = self.client
        step_simulation = self._step_simulation
        # The client id goes positionally: PyBullet parses keywords slower (0.3 us a call).
        for _ in self._substeps:
            step_simulation(cid)
        pose = self._base_pose
        body_i, body_g = self._bodies
        (ix, iy, _), (ax, ay, az, aw) = pose(body_i, cid)
        (gx, gy, _), (bx, by, bz, bw) = pose(body_g, cid)
        # Yaw from the quaternion, unwrapped against the last heading: a continuous heading,
        # as the kinematic model reports.
        iphi0, gphi0 = self._phi
        yaw = atan2(2.0 * (aw * az + ax * ay), 1.0 - 2.0 * (ay * ay + az * az))
        iphi = iphi0 + (yaw - iphi0 + _PI) % _TAU - _PI
        yaw = atan2(2.0 * (bw * bz + bx * by), 1.0 - 2.0 * (by * by + bz * bz))
        gphi = gphi0 + (yaw - gphi0 + _PI) % _TAU - _PI
        self._phi = (iphi, gphi)
        dx, dy = ix - gx, iy - gy
        # Bodies farther apart than their bounding circles cannot touch: skip the query.
        contact = dx * dx + dy * dy <= self._contact_range_sq and self._touching()
        truth = (ix, iy, iphi, gx, gy, gphi)
        seen = self.tracker.sample(truth)
        if self.gui:
            self._pace()
        return _observation(truth, seen, contact)

    def use_rng(self, rng: np.random.Generator) -> None:
        """Draw the start jitter and tracker noise from ``rng`` from the next game on.

        The tracker is made anew on it (it holds no state across games).
        """
        if not isinstance(rng, np.random.Generator):
            raise TypeError("rng: must be a numpy.random.Generator")
        self.rng = rng
        self.tracker = Tracker(self.params.tracker, rng)

    def truth(self) -> GameState:
        """The robots' true poses now [units, rad], without stepping or sampling the tracker."""
        if self.world is None:
            raise RuntimeError("PhysicsBackend.truth called before reset")
        ix, iy, iphi = self._pose(self.world.invader, self._phi[0])
        gx, gy, gphi = self._pose(self.world.guard, self._phi[1])
        return _state((ix, iy, iphi, gx, gy, gphi))

    def chassis(self) -> tuple[tuple[float, float], tuple[float, float]]:
        """Each chassis' ``(angle from upright [rad], centre height [m])``, invader then guard.

        The angle is 0 on its wheels; one pose read per robot gives both.
        """
        if self.world is None:
            raise RuntimeError("PhysicsBackend.chassis called before reset")
        out = []
        for body in (self.world.invader, self.world.guard):
            (_, _, z), (qx, qy, _, _) = self._base_pose(body, self.client)
            # z component of the chassis' up axis: R[2][2] of the quaternion's rotation.
            up = 1.0 - 2.0 * (qx * qx + qy * qy)
            out.append((math.acos(max(-1.0, min(1.0, up))), z))
        return out[0], out[1]

    def close(self) -> None:
        """Disconnect from PyBullet (idempotent)."""
        if self.client >= 0:
            with contextlib.suppress(Exception):
                self.pb.disconnect(physicsClientId=self.client)
            self.client = -1
        self.drives = None
        self.world = None
        self._snapshot = -1

    def __enter__(self) -> PhysicsBackend:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    # -- helpers -------------------------------------------------------------------------------

    def _build(self) -> None:
        # Robots parked at fixed poses, so that every game (placed by _place) starts from the
        # same world bits whether it was just built or restored.
        with quiet_output():
            self.world = build_world(
                self.pb,
                self.client,
                self.config,
                self.params,
                self.robot,
                _PARK[0],
                _PARK[1],
                visuals=self.gui,
            )
        self._snapshot = self.pb.saveState(physicsClientId=self.client)
        sep = self.params.wheel_separation
        self.drives = (
            WheelDrive(self.pb, self.client, self.world.invader, self.robot, sep),
            WheelDrive(self.pb, self.client, self.world.guard, self.robot, sep),
        )

    def _place(self, body: int, x: float, y: float, phi: float) -> None:
        # Standing on its wheels (base at axle height) at (x [m], y [m]), heading phi [rad].
        z = _ground(self.params, (x, y)) + self.robot.wheel_radius
        self.pb.resetBasePositionAndOrientation(
            body, [x, y, z], yaw_quaternion(phi), physicsClientId=self.client
        )

    def _pose(self, body: int, previous_phi: float) -> tuple[float, float, float]:
        # The base pose is the chassis' centre of mass, which the URDF puts at the link origin.
        (x, y, _), (qx, qy, qz, qw) = self.pb.getBasePositionAndOrientation(
            body, physicsClientId=self.client
        )
        yaw = math.atan2(2.0 * (qw * qz + qx * qy), 1.0 - 2.0 * (qy * qy + qz * qz))
        return x, y, previous_phi + (yaw - previous_phi + math.pi) % _TAU - math.pi

    def _touching(self) -> bool:
        # Bullet keeps manifold points up to a small positive distance; touching means <= 0.
        a, b = self._bodies
        for point in self.pb.getContactPoints(a, b, physicsClientId=self.client):
            if point[8] <= 0.0:
                return True
        return False

    def _pace(self) -> None:
        self._wall_clock += self.config.dt
        delay = self._wall_clock - time.perf_counter()
        if delay > 0.0:
            time.sleep(delay)


def _state(pose: tuple[float, ...], m: float = METRES_PER_UNIT) -> GameState:
    # Metres to game units; headings stay in radians.
    ix, iy, iphi, gx, gy, gphi = pose
    return GameState(Pose(ix / m, iy / m, iphi), Pose(gx / m, gy / m, gphi))


def _observation(
    truth: tuple[float, ...],
    seen: tuple[float, ...],
    contact: bool,
    m: float = METRES_PER_UNIT,
    new=tuple.__new__,
) -> Observation:
    # _state for both, built with tuple.__new__: the NamedTuples' own __new__ is a Python
    # function, and this runs every control step (1 us of the step's 10 us of Python).
    ix, iy, iphi, gx, gy, gphi = truth
    sx, sy, sphi, tx, ty, tphi = seen
    return new(
        Observation,
        (
            new(GameState, (new(Pose, (ix / m, iy / m, iphi)), new(Pose, (gx / m, gy / m, gphi)))),
            new(GameState, (new(Pose, (sx / m, sy / m, sphi)), new(Pose, (tx / m, ty / m, tphi)))),
            contact,
        ),
    )
