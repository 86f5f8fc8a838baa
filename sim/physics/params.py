"""The physics backend's parameters: floor, wet patches, rates, drive, tracker, starts.

Everything physical that is not the robot (the robot is its URDF, ``robots/urdf/husky.urdf``)
is a field of the frozen :class:`PhysicsParams`, checked when it is made; docs/physics.md
gives the measurement behind every default.
"""

from __future__ import annotations

from dataclasses import dataclass, field, fields

from sim.core.config import GameConfig
from sim.physics.tracker import TrackerParams
from sim.util.limits import MAX_HEADING_NOISE, MAX_POSITION_NOISE
from sim.util.validate import (
    ConfigError,
    check_choice,
    check_int,
    check_keys,
    check_number,
)

ROBOT_CONTACT = ("pass", "capture")
"""How the two robots' chassis meet: ``pass`` (they pass through each other; capture is the
centre-distance rule alone, the default) or ``capture`` (they collide, and a touch is capture)."""

ENGINES = ("pybullet", "mujoco")
"""The physics engines the robots can be simulated in: PyBullet (the default, every calibrated
figure of docs/physics.md) or MuJoCo (the same URDF, for sim-to-sim checks)."""

FRICTION_RANGE = (0.0, 10.0)
"""Allowed friction coefficients [-]: Bullet clamps a combined coefficient to 10."""
WHEEL_SEPARATION_RANGE = (0.0, 10.0)
"""Allowed wheel-separation multipliers ``s`` [-], open at 0."""
DEFAULT_SUBSTEPS = 2
"""Physics steps per 10 ms control period (200 Hz); see docs/physics.md for the measurement."""
DEFAULT_WHEEL_SEPARATION = 1.99
"""Calibrated wheel-separation multiplier ``s`` [-]; see ``scripts/measure/calibrate_drive.py``."""
MUJOCO_WHEEL_SEPARATION = 2.08
"""The multiplier ``s`` calibrated on the MuJoCo robots [-] (``scripts/measure/calibrate_drive.py
--engine mujoco``); see docs/physics.md."""
CALIBRATED_SEPARATION = {"pybullet": DEFAULT_WHEEL_SEPARATION, "mujoco": MUJOCO_WHEEL_SEPARATION}
"""Each engine's calibrated wheel-separation multiplier [-] (``PhysicsParams.for_engine``)."""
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
            check_number(f"patch.{name}", getattr(self, name))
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
    engine: str = "pybullet"
    """The physics engine: ``pybullet`` (default) or ``mujoco`` (``pip install .[mujoco]``).
    ``wheel_separation`` is not changed with it: :meth:`for_engine` gives an engine's
    calibrated multiplier."""

    def __post_init__(self) -> None:
        _check_friction("floor_friction", self.floor_friction)
        if not isinstance(self.patches, tuple) or not all(
            isinstance(p, WetPatch) for p in self.patches
        ):
            raise ConfigError("patches: must be a tuple of WetPatch")
        check_int("substeps", self.substeps, 1, 100)
        check_int("solver_iterations", self.solver_iterations, 1, 1000)
        check_choice("robot_contact", self.robot_contact, ROBOT_CONTACT)
        check_choice("engine", self.engine, ENGINES)
        check_number(
            "wheel_separation", self.wheel_separation, *WHEEL_SEPARATION_RANGE, low_open=True
        )
        if not isinstance(self.tracker, TrackerParams):
            raise ConfigError("tracker: must be a TrackerParams")
        check_number("start_position_jitter", self.start_position_jitter, 0.0, MAX_POSITION_NOISE)
        check_number("start_heading_jitter", self.start_heading_jitter, 0.0, MAX_HEADING_NOISE)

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
    def for_engine(cls, engine: str, **changes) -> PhysicsParams:
        """The default parameters on ``engine``, with its calibrated wheel separation."""
        check_choice("engine", engine, ENGINES)
        base = {"engine": engine, "wheel_separation": CALIBRATED_SEPARATION[engine]}
        return cls(**{**base, **changes})

    @classmethod
    def ideal(cls, **changes) -> PhysicsParams:
        """No tracker noise or latency and no start jitter (for comparisons and tests)."""
        base = {
            "tracker": TrackerParams(position_noise=0.0, heading_noise=0.0, latency=0),
            "start_position_jitter": 0.0,
            "start_heading_jitter": 0.0,
        }
        return cls(**{**base, **changes})


def check_patches(params: PhysicsParams, config: GameConfig) -> None:
    """Raise :class:`ConfigError` unless every wet patch lies inside the arena."""
    a = config.arena
    for patch in params.patches:
        if not (
            0.0 <= patch.x_min and patch.x_max <= a and 0.0 <= patch.y_min and patch.y_max <= a
        ):
            raise ConfigError(f"patch: {patch} must lie inside the arena [0, {a:g}]^2 units")


def _check_friction(name: str, value) -> None:
    check_number(name, value, *FRICTION_RANGE)


def _known(cls, data: dict, where: str) -> dict:
    return check_keys(where, data, [f.name for f in fields(cls)])
