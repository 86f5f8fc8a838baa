"""The physics backend on MuJoCo: the same two robots, rules, drive and tracker (docs/physics.md).

:class:`MujocoBackend` implements :class:`sim.core.backend.Backend` as
:class:`sim.physics.PhysicsBackend` does, with ``PhysicsParams(engine="mujoco")``: the world
(:mod:`sim.physics.mujoco.world`, built from the same URDF) is compiled once; each game resets
it to its reference state and places the robots at their start poses (plus the start jitter),
so a game depends only on its start, its commands and the generator: same seed, same bits.
Each control period the wheel commands come from the same differential-drive inverse
kinematics (:func:`sim.physics.drive.wheel_speeds`), MuJoCo takes ``params.substeps`` steps,
and the tracker samples both poses: the players see the tracker, the rules the truth. The
chassis pass through each other by default; under the touch rule they collide and a touch is
capture.
"""

from __future__ import annotations

import math
import os

import numpy as np

from sim.core.backend import Observation
from sim.core.config import GameConfig
from sim.core.policies import GameState, Pose
from sim.physics.drive import wheel_speeds
from sim.physics.mujoco.world import base_pose, build_mujoco_world, import_mujoco
from sim.physics.params import PhysicsParams
from sim.physics.pybullet.backend import TwoRobots, game_state_of, observation_of
from sim.physics.pybullet.world import ground_height, heading_from_quaternion
from sim.util.validate import ConfigError

_PARK = ((1.0, 1.0, 0.0), (3.0, 1.0, 0.0))
"""Where the robots stand in the model's reference state [m, m, rad] (as PyBullet's world)."""


class MujocoBackend(TwoRobots):
    """Two robots in MuJoCo behind the :class:`sim.core.backend.Backend` interface.

    ``rng`` supplies every random number (start jitter, tracker noise); ``urdf`` replaces the
    packaged robot. MuJoCo has no window here: ``gui`` is refused.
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
    ) -> None:
        if gui:
            raise ConfigError("gui: only with the pybullet engine (MuJoCo runs headless here)")
        self._setup(config, params or PhysicsParams(engine="mujoco"), rng, urdf)
        self.gui = False
        self.mj = import_mujoco()
        self.world = build_mujoco_world(self.config, self.params, self.robot, _PARK)
        self.data = self.mj.MjData(self.world.model)
        self._targets: dict[tuple[float, float], np.ndarray] = {}
        self._phi = (0.0, 0.0)
        self._last: list[float | None] = [None, None]  # each robot's turn rate in ctrl
        self._started = False
        self._touch = self.params.robot_contact == "capture"
        self._step = self.mj.mj_step
        self._model = self.world.model
        self._qpos = self.data.qpos
        self._addresses = self.world.qpos
        self._actuators = tuple(np.array(a) for a in self.world.actuators)
        self._substeps = self.params.substeps

    # -- Backend interface -------------------------------------------------------------------

    def reset(self, invader: Pose, guard: Pose) -> Observation:
        """Start a game: the robots at the given poses [units, rad] (plus jitter), at rest."""
        ix, iy, iphi, gx, gy, gphi = self._jittered_start(invader, guard)
        model, data = self.world.model, self.data
        self.mj.mj_resetData(model, data)
        self._last = [None, None]  # the reset zeroed the actuators' targets
        self._place(0, ix, iy, iphi)
        self._place(1, gx, gy, gphi)
        self.mj.mj_forward(model, data)
        self._phi = (iphi, gphi)
        self._started = True
        return self._first_observation((ix, iy, iphi, gx, gy, gphi))

    def step(self, invader_omega: float, guard_omega: float) -> Observation:
        """Advance one control period with the turn-rate commands [rad/s]."""
        if not self._started:
            raise RuntimeError("MujocoBackend.step called before reset")
        # The hot path (scripts/bench/physics.py --engine mujoco): a command is written to the
        # actuators only when it changes (the game holds a handful of them), locals throughout.
        if invader_omega != self._last[0]:
            self._command(0, self.speeds[0], invader_omega)
        if guard_omega != self._last[1]:
            self._command(1, self.speeds[1], guard_omega)
        self._step(self._model, self.data, self._substeps)
        qpos = self._qpos
        a_i, a_g = self._addresses
        ix, iy, _, qw, qx, qy, qz = qpos[a_i : a_i + 7].tolist()
        gx, gy, _, rw, rx, ry, rz = qpos[a_g : a_g + 7].tolist()
        iphi0, gphi0 = self._phi
        iphi = heading_from_quaternion((qx, qy, qz, qw), iphi0)
        gphi = heading_from_quaternion((rx, ry, rz, rw), gphi0)
        self._phi = (iphi, gphi)
        contact = self._touch and self._touching()
        truth = (ix, iy, iphi, gx, gy, gphi)
        seen = self.tracker.sample(truth)
        if self.estimator is not None:
            seen = self.estimator.update(seen)
        return observation_of(truth, seen, contact)

    def truth(self) -> GameState:
        """The robots' true poses now [units, rad], without stepping or sampling the tracker."""
        if not self._started:
            raise RuntimeError("MujocoBackend.truth called before reset")
        out = []
        for k, address in enumerate(self.world.qpos):
            x, y, _, q = base_pose(self.data.qpos, address)
            out += [x, y, heading_from_quaternion(q, self._phi[k])]
        return game_state_of(tuple(out))

    def chassis(self) -> tuple[tuple[float, float], tuple[float, float]]:
        """Each chassis' ``(angle from upright [rad], centre height [m])``, invader then guard."""
        if not self._started:
            raise RuntimeError("MujocoBackend.chassis called before reset")
        out = []
        for address in self.world.qpos:
            _, _, z, (qx, qy, _, _) = base_pose(self.data.qpos, address)
            up = 1.0 - 2.0 * (qx * qx + qy * qy)
            out.append((math.acos(max(-1.0, min(1.0, up))), z))
        return out[0], out[1]

    def close(self) -> None:
        """Release the simulation (idempotent; MuJoCo's memory goes with the objects)."""
        self._started = False

    def __enter__(self) -> MujocoBackend:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    # -- helpers -------------------------------------------------------------------------------

    def _command(self, k: int, v: float, omega: float) -> None:
        # Robot k's wheel targets for (v [m/s], omega [rad/s]): the same inverse kinematics and
        # wheel limit as PyBullet's drive (sim.physics.drive), each distinct command once.
        key = (v, omega)
        targets = self._targets.get(key)
        if targets is None:
            r = self.robot
            left, right = wheel_speeds(
                v, omega, r.wheel_radius, r.track, self.params.wheel_separation, r.wheel_velocity
            )
            n = len(r.left_wheel_joints)
            targets = self._targets[key] = np.array(
                [left] * n + [right] * (len(r.wheel_joints) - n)
            )
        self.data.ctrl[self._actuators[k]] = targets
        self._last[k] = omega

    def _place(self, k: int, x: float, y: float, phi: float) -> None:
        # Standing on its wheels (base at axle height) at (x [m], y [m]), heading phi [rad].
        a = self.world.qpos[k]
        z = ground_height(self.params, (x, y)) + self.robot.wheel_radius
        self.data.qpos[a : a + 7] = (x, y, z, math.cos(phi / 2), 0.0, 0.0, math.sin(phi / 2))

    def _touching(self) -> bool:
        a, b = self.world.chassis
        data = self.data
        for k in range(data.ncon):
            c = data.contact[k]
            if {int(c.geom1), int(c.geom2)} == {a, b} and c.dist <= 0.0:
                return True
        return False
