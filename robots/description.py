"""What the drive controller needs to know about the robot, read from its URDF (docs/rules.md §4).

The URDF is the one source of the robot's physical figures. This module finds its elements by
*name* (the joints, links and collision elements listed below), never by their order in the
file, and derives the rest: the wheel radius from the tyre's collision shape, the track and
wheelbase from the wheel joints' origins, the mass from the links' inertials.

Parsing needs yourdfpy, whose import (trimesh, scipy.spatial) takes about a second: longer than
ten physics games. So each description read is also stored in a small JSON cache, keyed by the
sha256 of the URDF's bytes, of this module's source and of yourdfpy's version; a changed file
is parsed afresh, and a missing or unreadable cache only costs the parse.
"""

from __future__ import annotations

import hashlib
import json
import math
import os
import tempfile
import xml.etree.ElementTree as ET
from dataclasses import asdict, dataclass
from importlib import metadata
from pathlib import Path

import numpy as np

from robots import urdf_path

BASE_LINK = "base_link"
"""The chassis link; its pose is the robot's pose."""
CHASSIS_COLLISION = "chassis"
"""Name of the chassis link's box collision element (the robot's envelope)."""
TYRE_COLLISION = "tyre"
"""Name of each wheel link's collision element (sphere or cylinder)."""
LEFT_WHEEL_JOINTS: tuple[str, str] = ("front_left_wheel_joint", "rear_left_wheel_joint")
"""Wheel joints of the left side, front first."""
RIGHT_WHEEL_JOINTS: tuple[str, str] = ("front_right_wheel_joint", "rear_right_wheel_joint")
"""Wheel joints of the right side, front first."""

_TOLERANCE = 1e-9  # [m]: left and right, front and rear must mirror each other exactly


class DescriptionError(ValueError):
    """A robot's URDF is missing, malformed or lacks what the simulation needs (named)."""


@dataclass(frozen=True)
class RobotDescription:
    """A skid-steer robot's figures as read from its URDF."""

    urdf_path: str
    """The file these figures come from."""
    wheel_radius: float
    """Tyre radius [m]."""
    track: float
    """Distance between the left and right wheel centres [m]."""
    wheelbase: float
    """Distance between the front and rear axles [m]."""
    total_mass: float
    """Sum of all link masses [kg]."""
    chassis_size: tuple[float, float, float]
    """Chassis box (the envelope): length, width, height [m]."""
    left_wheel_joints: tuple[str, ...]
    """Names of the left wheel joints."""
    right_wheel_joints: tuple[str, ...]
    """Names of the right wheel joints."""
    wheel_effort: float
    """Motor torque limit of each wheel joint [N m]."""
    wheel_velocity: float
    """Wheel speed limit [rad/s]."""
    wheel_shape: str
    """Tyre collision shape, ``sphere`` or ``cylinder``."""
    tyre_friction: float = 1.0
    """The tyres' friction coefficient [-] (the URDF's ``<contact><lateral_friction>``; the
    engines multiply it by the floor's)."""
    tyre_stiffness: float = 0.0
    """The tyres' contact stiffness [N/m] (``<contact><stiffness>``; 0: the engine's rigid
    default)."""
    tyre_damping: float = 0.0
    """The tyres' contact damping [N s/m] (``<contact><damping>``)."""
    chassis_friction: float = 0.5
    """The chassis' friction coefficient [-] (the base link's ``<contact><lateral_friction>``)."""

    @property
    def top_speed(self) -> float:
        """Forward speed at the wheel speed limit [m/s]."""
        return self.wheel_velocity * self.wheel_radius

    @property
    def wheel_joints(self) -> tuple[str, ...]:
        """All wheel joints, left side first."""
        return self.left_wheel_joints + self.right_wheel_joints


CACHE_ENV = "TERRITORY_CACHE_DIR"
"""Environment variable naming the cache directory (default ``$XDG_CACHE_HOME`` or
``~/.cache``, then ``guarding-territory/robots``); an empty value turns the cache off."""


def load_description(
    path: str | os.PathLike[str] | None = None, cache: bool = True
) -> RobotDescription:
    """Read a robot description; ``None`` reads the packaged Husky URDF.

    With ``cache`` a description parsed before from the same bytes comes from the cache (see
    the module docstring). Raises :class:`DescriptionError` naming the file and what is
    missing or wrong.
    """
    file = Path(path) if path is not None else urdf_path()
    where = f"robot URDF {file}"
    if not file.is_file():
        raise DescriptionError(f"{where}: no such file")
    entry = _cache_entry(file.read_bytes()) if cache else None
    if entry is not None:
        stored = _read_cached(entry)
        if stored is not None:
            return RobotDescription(urdf_path=str(file), **stored)
    description = _parse(file, where)
    if entry is not None:
        _write_cached(entry, description)
    return description


def _cache_dir() -> Path | None:
    configured = os.environ.get(CACHE_ENV)
    if configured is not None:
        return Path(configured) / "robots" if configured else None
    base = os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache"
    return Path(base) / "guarding-territory" / "robots"


def _cache_entry(urdf: bytes) -> Path | None:
    directory = _cache_dir()
    if directory is None:
        return None
    h = hashlib.sha256(urdf)
    h.update(Path(__file__).read_bytes())
    try:
        h.update(metadata.version("yourdfpy").encode())
    except metadata.PackageNotFoundError:
        return None
    return directory / f"{h.hexdigest()}.json"


def _read_cached(entry: Path) -> dict | None:
    try:
        data = json.loads(entry.read_text())
        data.pop("urdf_path")
        for name in ("chassis_size", "left_wheel_joints", "right_wheel_joints"):
            data[name] = tuple(data[name])
        RobotDescription(urdf_path="", **data)  # the fields still fit
        return data
    except (OSError, ValueError, KeyError, TypeError, AttributeError):
        return None


def _write_cached(entry: Path, description: RobotDescription) -> None:
    # A cache: written atomically (a reader sees all of it or nothing), failures ignored.
    try:
        entry.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=entry.parent, prefix=".tmp-", suffix=".json")
        with os.fdopen(fd, "w") as fh:
            json.dump(asdict(description), fh)
        os.replace(tmp, entry)
    except OSError:
        pass


def _parse(file: Path, where: str) -> RobotDescription:
    import yourdfpy  # heavy (trimesh): imported only to parse a file not in the cache

    try:
        # Check well-formedness first: yourdfpy falls back to a forgiving parser and then
        # fails with a bare KeyError, which says nothing useful.
        ET.parse(file)
        robot = yourdfpy.URDF.load(
            str(file), build_scene_graph=False, load_meshes=False, load_collision_meshes=False
        ).robot
    except (ET.ParseError, ValueError, KeyError, TypeError, AttributeError) as err:
        raise DescriptionError(f"{where}: not a valid URDF ({type(err).__name__}: {err})") from err
    return _describe(robot, str(file), where)


def _describe(robot, file: str, where: str) -> RobotDescription:
    joints = {j.name: j for j in robot.joints}
    links = {link.name: link for link in robot.links}
    if BASE_LINK not in links:
        raise DescriptionError(f"{where}: no link named {BASE_LINK!r}")
    chassis = _collision(links[BASE_LINK], CHASSIS_COLLISION, where)
    if chassis.geometry.box is None:
        raise DescriptionError(f"{where}: collision {CHASSIS_COLLISION!r} must be a <box>")
    size = tuple(float(s) for s in chassis.geometry.box.size)

    origins = {}
    radii = set()
    shapes = set()
    limits = set()
    for name in LEFT_WHEEL_JOINTS + RIGHT_WHEEL_JOINTS:
        joint = joints.get(name)
        if joint is None:
            raise DescriptionError(f"{where}: no joint named {name!r} (found: {', '.join(joints)})")
        if joint.type != "continuous":
            raise DescriptionError(f"{where}: joint {name!r} must be continuous, is {joint.type!r}")
        if joint.limit is None or joint.limit.effort is None or joint.limit.velocity is None:
            raise DescriptionError(f"{where}: joint {name!r} needs <limit effort=... velocity=...>")
        limits.add((float(joint.limit.effort), float(joint.limit.velocity)))
        origins[name] = np.asarray(joint.origin, dtype=float)[:3, 3]
        if joint.child not in links:
            raise DescriptionError(f"{where}: joint {name!r} names a missing link {joint.child!r}")
        tyre = _collision(links[joint.child], TYRE_COLLISION, where)
        shape, radius = _tyre(tyre, joint.child, where)
        shapes.add(shape)
        radii.add(radius)
    if len(radii) != 1 or len(shapes) != 1 or len(limits) != 1:
        raise DescriptionError(f"{where}: all four wheels must share tyre shape, radius and limits")
    (effort, velocity), radius = limits.pop(), radii.pop()

    fl, rl = (origins[n] for n in LEFT_WHEEL_JOINTS)
    fr, rr = (origins[n] for n in RIGHT_WHEEL_JOINTS)
    track, wheelbase = fl[1] - fr[1], fl[0] - rl[0]
    if abs((rl[1] - rr[1]) - track) > _TOLERANCE or abs((fr[0] - rr[0]) - wheelbase) > _TOLERANCE:
        raise DescriptionError(
            f"{where}: wheel joints must form a rectangle (front/rear, left/right)"
        )

    mass = sum(link.inertial.mass for link in robot.links if link.inertial is not None)
    contact = _contact(file, joints[LEFT_WHEEL_JOINTS[0]].child, "tyre")
    contact.update(_contact(file, BASE_LINK, "chassis"))
    values = {
        "wheel radius": radius,
        "track": track,
        "wheelbase": wheelbase,
        "total mass": mass,
        "effort": effort,
        "velocity": velocity,
        "chassis size": min(size),
    }
    for label, value in values.items():
        if not (math.isfinite(value) and value > 0.0):
            raise DescriptionError(f"{where}: {label} must be > 0, got {value!r}")
    return RobotDescription(
        urdf_path=file,
        wheel_radius=radius,
        track=float(track),
        wheelbase=float(wheelbase),
        total_mass=float(mass),
        chassis_size=size,  # type: ignore[arg-type]
        left_wheel_joints=LEFT_WHEEL_JOINTS,
        right_wheel_joints=RIGHT_WHEEL_JOINTS,
        wheel_effort=effort,
        wheel_velocity=velocity,
        wheel_shape=shapes.pop(),
        **contact,
    )


def _contact(file: str, link: str, part: str) -> dict[str, float]:
    # PyBullet's <contact> extension of a link (yourdfpy does not read it): the values a second
    # engine needs to give the tyres (or the chassis) the same friction and compliance.
    found: dict[str, float] = {}
    names = {"lateral_friction": f"{part}_friction"}
    if part == "tyre":
        names.update(stiffness="tyre_stiffness", damping="tyre_damping")
    for element in ET.parse(file).getroot().iter("link"):
        if element.get("name") != link:
            continue
        for tag, field in names.items():
            value = element.find(f"contact/{tag}")
            if value is not None and value.get("value") is not None:
                found[field] = float(value.get("value"))
    return found


def _collision(link, name: str, where: str):
    for collision in link.collisions:
        if collision.name == name:
            return collision
    raise DescriptionError(f"{where}: link {link.name!r} has no <collision name={name!r}>")


def _tyre(collision, link: str, where: str) -> tuple[str, float]:
    geometry = collision.geometry
    if geometry.sphere is not None:
        return "sphere", float(geometry.sphere.radius)
    if geometry.cylinder is not None:
        return "cylinder", float(geometry.cylinder.radius)
    raise DescriptionError(f"{where}: link {link!r} tyre must be a <sphere> or <cylinder>")
