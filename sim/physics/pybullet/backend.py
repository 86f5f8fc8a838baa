"""The physics backend: two Husky-like robots in PyBullet (docs/rules.md §4, paper 7).

:class:`PhysicsBackend` implements :class:`sim.core.backend.Backend`. The world is built once, from
scratch (``resetSimulation``), with the robots parked, and saved (``saveState``); each game
restores that snapshot and places the robots at their start poses. A game so depends only on
its start poses, its commands and the generator: same seed, same payoff, to the bit, whatever
games came before (a restored world and a freshly built one give the same bits; the tests
compare them). Each control period (``config.dt``) the wheel-velocity controllers
(:mod:`sim.physics.drive`) turn both players' commands into wheel speeds, PyBullet takes
``params.substeps`` fixed steps, and the tracker (:mod:`sim.physics.tracker`) samples both
poses: the players see only the tracker, the rules see the truth. By default the two chassis
pass through each other and capture is the referee's centre-distance rule alone
(``PhysicsParams.robot_contact = "pass"``); under the touch rule (``"capture"``) they collide
and a touch also counts as capture.

Units: the interface is in game units and radians, like every backend; inside, metres
(``METRES_PER_UNIT``).
"""

from __future__ import annotations

import contextlib
import math
import os
import time

import numpy as np

from sim.core.backend import Observation
from sim.core.config import METRES_PER_UNIT, GameConfig
from sim.core.policies import GameState, Pose
from sim.core.starts import start_jitter
from sim.physics.drive import WheelDrive
from sim.physics.estimator import PoseFilter
from sim.physics.params import PhysicsParams, check_patches
from sim.physics.pybullet.world import (
    World,
    build_world,
    ground_height,
    heading_from_quaternion,
    import_pybullet,
    quiet_output,
    robot_description,
    yaw_quaternion,
)
from sim.physics.tracker import Tracker
from sim.util.validate import ConfigError

CONTACT_MARGIN = 0.05
"""Slack added to the robots' bounding-circle distance before contact is queried [m]."""

_PARK = ((1.0, 1.0, 0.0), (3.0, 1.0, 0.0))
"""Where the robots stand when the world is built, before a game places them [m, m, rad]."""


class TwoRobots:
    """What the two-robot backends of both engines share.

    PyBullet's (:class:`PhysicsBackend`) and MuJoCo's
    (:class:`sim.physics.mujoco.backend.MujocoBackend`): their checks, the robot, the tracker
    and its estimator, the forward speeds, the jittered start, the first observation and
    :meth:`use_rng`. Each calls :meth:`_setup` first and keeps its own world and stepping.
    """

    def _setup(
        self,
        config: GameConfig | None,
        params: PhysicsParams,
        rng: np.random.Generator,
        urdf: str | os.PathLike[str] | None,
    ) -> None:
        self.config = config or GameConfig()
        self.params = params
        if not isinstance(rng, np.random.Generator):
            raise TypeError("rng: must be a numpy.random.Generator")
        check_patches(self.params, self.config)
        self.robot = robot_description(urdf)
        self.rng = rng
        self.tracker = Tracker(self.params.tracker, rng)
        self.estimator = (
            PoseFilter(self.params.tracker, self.config.dt)
            if self.params.tracker.filter == "kalman"
            else None
        )
        """The state estimator the fixes pass through, if any (it holds one game's state)."""
        m = METRES_PER_UNIT
        self.speeds = (self.config.invader_speed * m, self.config.guard_speed * m)
        """Forward speeds of the invader and the guard [m/s]."""

    def _jittered_start(self, invader: Pose, guard: Pose) -> tuple[float, ...]:
        # Both start poses [units, rad] in metres, plus the start jitter drawn from rng:
        # (ix, iy, iphi, gx, gy, gphi) [m, m, rad, m, m, rad].
        m, p = METRES_PER_UNIT, self.params
        start = np.array(
            [invader[0] * m, invader[1] * m, invader[2], guard[0] * m, guard[1] * m, guard[2]]
        )
        noise = start_jitter(self.rng, p.start_position_jitter, p.start_heading_jitter)
        if noise is not None:
            start = start + noise
        return tuple(float(v) for v in start)

    def _first_observation(self, truth: tuple[float, ...]) -> Observation:
        # The game's first look: the tracker (and its estimator) start on the true poses [m].
        seen = self.tracker.reset(truth)
        if self.estimator is not None:
            seen = self.estimator.reset(seen)
        return Observation(game_state_of(truth), game_state_of(seen), False)

    def use_rng(self, rng: np.random.Generator) -> None:
        """Draw the start jitter and tracker noise from ``rng`` from the next game on.

        The tracker is made anew on it (it holds no state across games). The generator the
        backend already draws from changes nothing: its tracker keeps its noise block.
        """
        if not isinstance(rng, np.random.Generator):
            raise TypeError("rng: must be a numpy.random.Generator")
        if rng is self.rng:
            return
        self.rng = rng
        self.tracker = Tracker(self.params.tracker, rng)


class PhysicsBackend(TwoRobots):
    """Two robots in PyBullet behind the :class:`sim.core.backend.Backend` interface.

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
        self._setup(config, params or PhysicsParams(), rng, urdf)
        if self.params.engine != "pybullet":
            raise ConfigError(
                f"engine: PhysicsBackend runs PyBullet, not {self.params.engine} "
                "(sim.physics.engines.robots_backend picks the engine)"
            )
        self.gui = gui
        self.pb = import_pybullet()
        with quiet_output():
            self.client = self.pb.connect(self.pb.GUI if gui else self.pb.DIRECT)
        if self.client < 0:
            raise RuntimeError("PyBullet: could not connect (GUI needs a display)")
        self.world: World | None = None
        self.rebuild = rebuild
        self._snapshot = -1  # PyBullet state id of the freshly built world, -1: none yet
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
        ix, iy, iphi, gx, gy, gphi = self._jittered_start(invader, guard)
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
        self._wall_clock = time.perf_counter()
        return self._first_observation((ix, iy, iphi, gx, gy, gphi))

    def step(self, invader_omega: float, guard_omega: float) -> Observation:
        """Advance one control period with the turn-rate commands [rad/s]."""
        drives = self.drives
        if drives is None:
            raise RuntimeError("PhysicsBackend.step called before reset")
        # The hot path (scripts/bench/physics.py): locals, one PyBullet call per quantity.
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
        (ix, iy, _), q_i = pose(body_i, cid)
        (gx, gy, _), q_g = pose(body_g, cid)
        iphi0, gphi0 = self._phi
        iphi = heading_from_quaternion(q_i, iphi0)
        gphi = heading_from_quaternion(q_g, gphi0)
        self._phi = (iphi, gphi)
        dx, dy = ix - gx, iy - gy
        # Bodies farther apart than their bounding circles cannot touch: skip the query.
        contact = dx * dx + dy * dy <= self._contact_range_sq and self._touching()
        truth = (ix, iy, iphi, gx, gy, gphi)
        seen = self.tracker.sample(truth)
        if self.estimator is not None:
            seen = self.estimator.update(seen)
        if self.gui:
            self._pace()
        return observation_of(truth, seen, contact)

    def truth(self) -> GameState:
        """The robots' true poses now [units, rad], without stepping or sampling the tracker."""
        if self.world is None:
            raise RuntimeError("PhysicsBackend.truth called before reset")
        ix, iy, iphi = self._pose(self.world.invader, self._phi[0])
        gx, gy, gphi = self._pose(self.world.guard, self._phi[1])
        return game_state_of((ix, iy, iphi, gx, gy, gphi))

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
        z = ground_height(self.params, (x, y)) + self.robot.wheel_radius
        self.pb.resetBasePositionAndOrientation(
            body, [x, y, z], yaw_quaternion(phi), physicsClientId=self.client
        )

    def _pose(self, body: int, previous_phi: float) -> tuple[float, float, float]:
        # The base pose is the chassis' centre of mass, which the URDF puts at the link origin.
        (x, y, _), q = self.pb.getBasePositionAndOrientation(body, physicsClientId=self.client)
        return x, y, heading_from_quaternion(q, previous_phi)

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


def game_state_of(pose: tuple[float, ...], m: float = METRES_PER_UNIT) -> GameState:
    """Both poses ``(ix, iy, iphi, gx, gy, gphi)`` [m, rad] as a state in game units."""
    ix, iy, iphi, gx, gy, gphi = pose
    return GameState(Pose(ix / m, iy / m, iphi), Pose(gx / m, gy / m, gphi))


def observation_of(
    truth: tuple[float, ...],
    seen: tuple[float, ...],
    contact: bool,
    m: float = METRES_PER_UNIT,
    new=tuple.__new__,
) -> Observation:
    # game_state_of for both, built with tuple.__new__: the NamedTuples' own __new__ is a Python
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
