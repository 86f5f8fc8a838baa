"""The team game on the robots: ``N`` invaders and ``M`` guards in PyBullet (docs/rules.md §6).

:class:`PhysicsTeamBackend` implements :class:`sim.team.backend.TeamBackend` as
:class:`sim.physics.PhysicsBackend` implements the two-player interface, on the same world
(:func:`sim.physics.pybullet.world.build_team_world`: the arena, then the invaders, then the
guards):

- built once with the robots parked, saved (``saveState``) and restored for every game, so a
  game depends only on its starts, its commands and the generator (a restored world and a
  freshly built one give the same bits);
- each robot driven by its own :class:`sim.physics.drive.WheelDrive`;
- one :class:`sim.physics.tracker.Tracker` (and, if asked, one Kalman
  :class:`sim.physics.estimator.PoseFilter`) for every robot: the players see only its poses,
  the rules judge the truth;
- the start jitter drawn as the two-player backend draws it, robot after robot;
- the chassis pass through each other by default; under the touch rule
  (``robot_contact = "capture"``) every chassis collides with every other and an
  invader-guard touch is reported in :attr:`TeamObservation.contact` (a capture).

The draws come in the two-player backend's order (the start jitter, then the tracker's noise
blocks), the two robots of a ``1v1`` world are its bodies, and the PyBullet calls of a step
are its calls: a ``1v1`` game here is the two-player game on the robots, to the bit.

A finished invader is **held**: from the first step at which it is no longer playing, its
wheels are commanded to rest and, after every physics step, its base is put back at the pose
it finished at with zero velocity (``resetBasePositionAndOrientation``,
``resetBaseVelocity``); it reports that pose, exactly, from then on. Under the touch rule its
chassis also stops colliding with other chassis (floor and walls only), so a guard that
captured it can drive off and the rest of the game does not bump into a body every rule
ignores. The next reset gives it its collision mask back.

Units: the interface is in game units and radians; inside, metres (``METRES_PER_UNIT``).
"""

from __future__ import annotations

import contextlib
import math
import os
import time

import numpy as np

from sim.core.config import METRES_PER_UNIT, GameConfig
from sim.core.starts import start_jitter
from sim.physics.drive import WheelDrive
from sim.physics.estimator import PoseFilter
from sim.physics.params import PhysicsParams, check_patches
from sim.physics.pybullet.backend import CONTACT_MARGIN
from sim.physics.pybullet.world import (
    TeamWorld,
    build_team_world,
    ground_height,
    heading_from_quaternion,
    import_pybullet,
    quiet_output,
    robot_description,
    yaw_quaternion,
)
from sim.physics.tracker import Tracker
from sim.team.backend import TeamObservation
from sim.team.rules import MAX_PLAYERS
from sim.util.validate import ConfigError

_ZERO = (0.0, 0.0, 0.0)
_new = tuple.__new__  # NamedTuples' own __new__ is a Python function; this runs every step

PARK_SPACING = 2.0
"""Distance between the robots' parking spots in the built world [m] (two chassis diagonals
apart: parked robots never touch)."""


def park_pose(k: int) -> tuple[float, float, float]:
    """Where robot ``k`` (invaders first) stands when the world is built [m, m, rad].

    Rows of four from ``(1, 1)``, :data:`PARK_SPACING` apart: the first two spots are the
    two-player world's. Every game places the robots at their starts before the first step.
    """
    return (1.0 + PARK_SPACING * (k % 4), 1.0 + PARK_SPACING * (k // 4), 0.0)


class PhysicsTeamBackend:
    """``N`` invaders and ``M`` guards in PyBullet behind :class:`sim.team.backend.TeamBackend`.

    ``teams`` is ``(N, M)``, ``1 <= N, M <= 8``. ``rng`` supplies every random number (start
    jitter, tracker noise). ``gui=True`` opens PyBullet's window and paces the game to real
    time; ``urdf`` replaces the packaged robot; ``rebuild=True`` builds the world from scratch
    for every game instead of restoring the snapshot (the same bits, for checking exactly that).
    """

    name = "physics"

    def __init__(
        self,
        config: GameConfig | None = None,
        params: PhysicsParams | None = None,
        *,
        teams: tuple[int, int],
        rng: np.random.Generator,
        gui: bool = False,
        urdf: str | os.PathLike[str] | None = None,
        rebuild: bool = False,
    ) -> None:
        self.config = config or GameConfig()
        self.params = params or PhysicsParams()
        if not isinstance(rng, np.random.Generator):
            raise TypeError("rng: must be a numpy.random.Generator")
        n, m = teams
        if not (1 <= n <= MAX_PLAYERS and 1 <= m <= MAX_PLAYERS):
            raise ConfigError(f"teams: must be (N, M) with 1 <= N, M <= {MAX_PLAYERS}, got {teams}")
        check_patches(self.params, self.config)
        if self.params.engine != "pybullet":
            raise ConfigError(
                f"engine: the team game's robots run on pybullet only, not {self.params.engine}"
            )
        self.teams = (n, m)
        self.robot = robot_description(urdf)
        self.rng = rng
        self.gui = gui
        self.rebuild = rebuild
        self.pb = import_pybullet()
        with quiet_output():
            self.client = self.pb.connect(self.pb.GUI if gui else self.pb.DIRECT)
        if self.client < 0:
            raise RuntimeError("PyBullet: could not connect (GUI needs a display)")
        self.world: TeamWorld | None = None
        self._snapshot = -1
        robots = n + m
        self.tracker = Tracker(self.params.tracker, rng, robots)
        self.estimator = (
            PoseFilter(self.params.tracker, self.config.dt, robots)
            if self.params.tracker.filter == "kalman"
            else None
        )
        """The state estimator the fixes pass through, if any (it holds one game's state)."""
        u = METRES_PER_UNIT
        self.speeds = (self.config.invader_speed * u, self.config.guard_speed * u)
        """Forward speeds of an invader and of a guard [m/s]."""
        self.drives: tuple[WheelDrive, ...] = ()
        """Wheel controllers of the invaders then the guards (set when the world is built)."""
        self._bodies: tuple[int, ...] = ()
        self._substeps = range(self.params.substeps)
        self._step_simulation = self.pb.stepSimulation
        self._base_pose = self.pb.getBasePositionAndOrientation
        self._truth: list[float] = []  # every robot's true (x, y, phi) [m, rad], in turn
        self._held: set[int] = set()  # the invaders held
        self._pins: list[tuple[int, tuple]] = []  # (body, its held pose) of the held invaders
        self._moving: list[tuple[int, int]] = []  # (index into the pose vector, body), the rest
        self._guard_drives: tuple[WheelDrive, ...] = ()
        self._reset_pose = self.pb.resetBasePositionAndOrientation
        self._reset_velocity = self.pb.resetBaseVelocity
        self._no_contact = np.zeros(n, dtype=bool)
        self._no_contact.flags.writeable = False  # shared by every step under the pass rule
        self._unpaired: list[tuple[int, int]] = []  # chassis pairs a hold turned off
        self._per_unit = np.array([u, u, 1.0] * (2 * robots))  # [m/unit]; phi stays [rad]
        length, width, _ = self.robot.chassis_size
        reach = 2.0 * math.hypot(length / 2, width / 2) + CONTACT_MARGIN
        self._touch = self.params.robot_contact == "capture"
        self._contact_range_sq = reach * reach
        self._wall_clock = 0.0

    # -- TeamBackend interface --------------------------------------------------------------

    def reset(self, invaders: np.ndarray, guards: np.ndarray) -> TeamObservation:
        """Start a game: the robots at the given poses [units, rad] (plus jitter), at rest."""
        n, m = self.teams
        inv = np.asarray(invaders, dtype=np.float64).reshape(-1, 3)
        grd = np.asarray(guards, dtype=np.float64).reshape(-1, 3)
        if (len(inv), len(grd)) != (n, m):
            raise ValueError(
                f"reset: this backend plays {n}v{m}, got {len(inv)} invaders and {len(grd)} guards"
            )
        u, p = METRES_PER_UNIT, self.params
        start = np.array([v for x, y, phi in (*inv, *grd) for v in (x * u, y * u, phi)])
        noise = start_jitter(self.rng, p.start_position_jitter, p.start_heading_jitter, n + m)
        if noise is not None:
            start = start + noise
        truth = [float(v) for v in start]
        if self.world is None or self.rebuild:
            self._build()
        else:
            self.pb.restoreState(self._snapshot, physicsClientId=self.client)
        for a, b in self._unpaired:  # the touch rule's pairs the last game's holds turned off
            self.pb.setCollisionFilterPair(a, b, -1, -1, 1, physicsClientId=self.client)
        self._unpaired = []
        for k, body in enumerate(self._bodies):
            self._place(body, *truth[3 * k : 3 * k + 3])
        for drive in self.drives:
            drive.restart()
        self._held = set()
        self._pins = []
        self._moving = [(3 * k, body) for k, body in enumerate(self._bodies)]
        self._truth = truth
        self._wall_clock = time.perf_counter()
        seen = self.tracker.reset(tuple(truth))
        if self.estimator is not None:
            seen = self.estimator.reset(seen)
        return self._observation(truth, seen, np.zeros(n, dtype=bool))

    def step(
        self, invader_omegas: np.ndarray, guard_omegas: np.ndarray, playing: np.ndarray
    ) -> TeamObservation:
        """Advance one control period with the turn-rate commands [rad/s].

        ``playing`` (``bool[N]``) marks the invaders still in the game; the others are held
        where they finished (see the module's docstring) and their commands are ignored.
        """
        if not self._truth:
            raise RuntimeError("PhysicsTeamBackend.step called before reset")
        # The hot path (scripts/bench/team_physics.py): Python lists and locals, one PyBullet
        # call a quantity; the drives skip commands they already hold.
        drives = self.drives
        v_i, v_g = self.speeds
        held = self._held
        play = playing.tolist()
        for i, omega in enumerate(invader_omegas.tolist()):
            if play[i]:
                drives[i].command(v_i, omega)
            elif i not in held:
                self._hold(i)
        for drive, omega in zip(self._guard_drives, guard_omegas.tolist(), strict=True):
            drive.command(v_g, omega)
        cid = self.client
        step_simulation = self._step_simulation
        for _ in self._substeps:
            step_simulation(cid)
        for body, (position, orientation) in self._pins:
            self._reset_pose(body, position, orientation, cid)
            self._reset_velocity(body, _ZERO, _ZERO, cid)
        pose = self._base_pose
        truth = self._truth
        for j, body in self._moving:
            (x, y, _), q = pose(body, cid)
            truth[j] = x
            truth[j + 1] = y
            truth[j + 2] = heading_from_quaternion(q, truth[j + 2])
        contact = self._no_contact
        if self._touch:
            contact = np.zeros(self.teams[0], dtype=bool)
            self._contacts(play, contact)
        seen = self.tracker.sample(tuple(truth))
        if self.estimator is not None:
            seen = self.estimator.update(seen)
        if self.gui:
            self._pace()
        return self._observation(truth, seen, contact)

    def use_rng(self, rng: np.random.Generator) -> None:
        """Draw the start jitter and tracker noise from ``rng`` from the next game on.

        As :meth:`sim.physics.PhysicsBackend.use_rng`: the tracker is made anew on it; the
        generator already in use changes nothing.
        """
        if not isinstance(rng, np.random.Generator):
            raise TypeError("rng: must be a numpy.random.Generator")
        if rng is self.rng:
            return
        self.rng = rng
        self.tracker = Tracker(self.params.tracker, rng, sum(self.teams))

    def close(self) -> None:
        """Disconnect from PyBullet (idempotent)."""
        if self.client >= 0:
            with contextlib.suppress(Exception):
                self.pb.disconnect(physicsClientId=self.client)
            self.client = -1
        self.drives = ()
        self.world = None
        self._truth = []
        self._snapshot = -1

    def __enter__(self) -> PhysicsTeamBackend:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    # -- helpers -------------------------------------------------------------------------------

    def _build(self) -> None:
        # Robots parked at fixed spots, so that every game starts from the same world bits
        # whether it was just built or restored.
        n, m = self.teams
        with quiet_output():
            self.world = build_team_world(
                self.pb,
                self.client,
                self.config,
                self.params,
                self.robot,
                tuple(park_pose(k) for k in range(n)),
                tuple(park_pose(n + g) for g in range(m)),
                visuals=self.gui,
            )
        self._snapshot = self.pb.saveState(physicsClientId=self.client)
        self._bodies = (*self.world.invaders, *self.world.guards)
        self._unpaired = []
        sep = self.params.wheel_separation
        self.drives = tuple(
            WheelDrive(self.pb, self.client, body, self.robot, sep) for body in self._bodies
        )
        self._guard_drives = self.drives[n:]

    def _place(self, body: int, x: float, y: float, phi: float) -> None:
        # Standing on its wheels (base at axle height) at (x [m], y [m]), heading phi [rad].
        z = ground_height(self.params, (x, y)) + self.robot.wheel_radius
        self.pb.resetBasePositionAndOrientation(
            body, [x, y, z], yaw_quaternion(phi), physicsClientId=self.client
        )

    def _hold(self, i: int) -> None:
        # Invader i has just finished: it stays at the pose it finished at, wheels at rest.
        body = self._bodies[i]
        self.drives[i].command(0.0, 0.0)
        position, orientation = self._base_pose(body, self.client)
        self._held.add(i)
        self._pins.append((body, (position, orientation)))
        self._moving = [(j, b) for j, b in self._moving if b != body]
        if self._touch:
            # Pair filters, not the chassis' collision mask: PyBullet re-inserts a body whose
            # mask changes, and the restored world would no longer be the built one.
            for other in self._bodies:
                if other != body:
                    self.pb.setCollisionFilterPair(
                        body, other, -1, -1, 0, physicsClientId=self.client
                    )
                    self._unpaired.append((body, other))

    def _contacts(self, playing: list[bool], contact: np.ndarray) -> None:
        # Under the touch rule: each invader still playing against every guard. Bodies farther
        # apart than their bounding circles cannot touch: the contact query is skipped.
        n, m = self.teams
        truth, bodies, reach = self._truth, self._bodies, self._contact_range_sq
        for i in range(n):
            if not playing[i]:
                continue
            ix, iy = truth[3 * i], truth[3 * i + 1]
            for g in range(n, n + m):
                dx, dy = ix - truth[3 * g], iy - truth[3 * g + 1]
                if dx * dx + dy * dy <= reach and self._touching(bodies[i], bodies[g]):
                    contact[i] = True
                    break

    def _touching(self, a: int, b: int) -> bool:
        # Bullet keeps manifold points up to a small positive distance; touching means <= 0.
        for point in self.pb.getContactPoints(a, b, physicsClientId=self.client):
            if point[8] <= 0.0:
                return True
        return False

    def _observation(self, truth, seen, contact: np.ndarray) -> TeamObservation:
        # Metres to game units, headings stay in radians (a division, as the two-player
        # backend converts: the same bits).
        # One array for both, its four quarters returned as views (a new array every step).
        n, k = self.teams[0], len(self._bodies)
        both = np.fromiter((*truth, *seen), np.float64, 6 * k)
        poses = (both / self._per_unit).reshape(-1, 3)
        return _new(
            TeamObservation, (poses[:n], poses[n:k], poses[k : k + n], poses[k + n :], contact)
        )

    def _pace(self) -> None:
        self._wall_clock += self.config.dt
        delay = self._wall_clock - time.perf_counter()
        if delay > 0.0:
            time.sleep(delay)
