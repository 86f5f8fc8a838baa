"""The robot URDF: package data, figures read back by name, clear errors for bad files."""

import sys
import xml.etree.ElementTree as ET

import pytest

from robots import urdf_path
from robots.description import (
    LEFT_WHEEL_JOINTS,
    RIGHT_WHEEL_JOINTS,
    DescriptionError,
    load_description,
)

URDF = urdf_path()


def _joint(root, name):
    (joint,) = [j for j in root.iter("joint") if j.get("name") == name]
    return joint


def test_packaged_urdf_is_found():
    assert URDF.is_file()
    assert URDF.name == "husky.urdf"


def test_description_matches_the_file_element_by_element():
    root = ET.parse(URDF).getroot()
    robot = load_description()
    fl, fr, rl = (
        [float(v) for v in _joint(root, n).find("origin").get("xyz").split()]
        for n in ("front_left_wheel_joint", "front_right_wheel_joint", "rear_left_wheel_joint")
    )
    assert robot.track == pytest.approx(fl[1] - fr[1], abs=1e-12)
    assert robot.wheelbase == pytest.approx(fl[0] - rl[0], abs=1e-12)
    limit = _joint(root, "front_left_wheel_joint").find("limit")
    assert robot.wheel_effort == float(limit.get("effort"))
    assert robot.wheel_velocity == float(limit.get("velocity"))
    masses = [float(m.get("value")) for m in root.iter("mass")]
    assert robot.total_mass == pytest.approx(sum(masses), abs=1e-12)
    (chassis,) = [c for c in root.iter("collision") if c.get("name") == "chassis"]
    size = tuple(float(v) for v in chassis.find("geometry/box").get("size").split())
    assert robot.chassis_size == size
    assert robot.left_wheel_joints == LEFT_WHEEL_JOINTS
    assert robot.right_wheel_joints == RIGHT_WHEEL_JOINTS


def test_description_has_the_husky_figures_of_the_spec():
    robot = load_description()
    assert robot.wheel_radius == pytest.approx(0.165)
    assert robot.track == pytest.approx(0.555)
    assert robot.wheelbase == pytest.approx(0.512)
    assert robot.total_mass == pytest.approx(50.0)
    assert robot.chassis_size == pytest.approx((0.990, 0.670, 0.390))
    assert robot.top_speed == pytest.approx(1.0, abs=1e-3)
    assert robot.wheel_shape == "sphere"


def test_parsing_does_not_depend_on_element_order(tmp_path):
    tree = ET.parse(URDF)
    root = tree.getroot()
    children = list(root)
    for child in children:
        root.remove(child)
    for child in reversed(children):  # joints before links, right before left
        root.append(child)
    shuffled = tmp_path / "shuffled.urdf"
    tree.write(shuffled)
    a, b = load_description(), load_description(shuffled)
    assert (a.track, a.wheelbase, a.wheel_radius, a.total_mass) == (
        b.track,
        b.wheelbase,
        b.wheel_radius,
        b.total_mass,
    )


def test_missing_urdf_names_the_path(tmp_path):
    missing = tmp_path / "nope.urdf"
    with pytest.raises(DescriptionError, match=r"nope\.urdf.*no such file"):
        load_description(missing)


def test_broken_xml_is_a_config_error(tmp_path):
    broken = tmp_path / "broken.urdf"
    broken.write_text("<robot name='x'><link name='base_link'>")
    with pytest.raises(DescriptionError, match=r"broken\.urdf.*not a valid URDF"):
        load_description(broken)


def test_missing_wheel_joint_is_named(tmp_path):
    text = URDF.read_text().replace("rear_right_wheel_joint", "rear_right_axle")
    bad = tmp_path / "renamed.urdf"
    bad.write_text(text)
    with pytest.raises(DescriptionError, match="no joint named 'rear_right_wheel_joint'"):
        load_description(bad)


def test_missing_limit_is_named(tmp_path):
    text = URDF.read_text().replace('<limit effort="60.0" velocity="6.0606"/>', "", 1)
    bad = tmp_path / "nolimit.urdf"
    bad.write_text(text)
    with pytest.raises(DescriptionError, match=r"needs <limit effort=\.\.\. velocity=\.\.\.>"):
        load_description(bad)


def test_the_cache_is_keyed_by_the_file_and_equals_a_fresh_parse(tmp_path, monkeypatch):
    monkeypatch.setenv("TERRITORY_CACHE_DIR", str(tmp_path / "cache"))
    fresh = load_description(cache=False)
    first = load_description()
    assert first == fresh and len(list((tmp_path / "cache").rglob("*.json"))) == 1
    # From the cache: yourdfpy is not imported at all (None in sys.modules makes import fail).
    monkeypatch.setitem(sys.modules, "yourdfpy", None)
    assert load_description() == fresh
    # Another file (here: a larger tyre) is parsed afresh, not taken from the cache.
    tree = ET.parse(URDF)
    for sphere in tree.getroot().iter("sphere"):
        sphere.set("radius", "0.2")
    other = tmp_path / "big-tyres.urdf"
    tree.write(other)
    with pytest.raises(ImportError):
        load_description(other)
    monkeypatch.delitem(sys.modules, "yourdfpy")
    assert load_description(other).wheel_radius == 0.2
    # A damaged cache entry is ignored and rewritten.
    for entry in (tmp_path / "cache").rglob("*.json"):
        entry.write_text("{not json")
    assert load_description() == fresh
