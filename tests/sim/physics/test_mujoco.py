"""The MuJoCo engine: the same robots, rules and calibration; determinism; bad input."""

import math
import subprocess
import sys

import numpy as np
import pytest

from sim.core.backend import KinematicBackend
from sim.core.config import METRES_PER_UNIT, GameConfig
from sim.core.game import play_game
from sim.core.policies import FixedInvader, Guard, Pose
from sim.physics import PhysicsBackend, PhysicsParams, WetPatch
from sim.physics.calibration import measure_turn
from sim.physics.engines import robots_backend
from sim.physics.mujoco.backend import MujocoBackend
from sim.physics.params import CALIBRATED_SEPARATION
from sim.registry import make_backend, make_team_backend
from sim.util.validate import ConfigError

pytestmark = pytest.mark.physics

C = GameConfig()
I0, G0 = Pose(5.0, 5.0, 0.0), Pose(5.0, 25.0, 0.0)
FAR_GUARD = Pose(3.0, 27.0, math.pi / 2)


def mujoco(params=None, seed=0):
    params = params or PhysicsParams.ideal(engine="mujoco", wheel_separation=2.08)
    return robots_backend(C, params, rng=np.random.default_rng(seed))


def ne_game(backend):
    return play_game(backend, FixedInvader(C, "ne"), Guard(C, "optimal"), I0, G0)


def test_the_engine_is_chosen_by_the_parameters():
    assert isinstance(mujoco(), MujocoBackend)
    assert isinstance(make_backend("physics", C, rng=np.random.default_rng(0)), PhysicsBackend)
    b = make_backend(
        "physics", C, rng=np.random.default_rng(0), params=PhysicsParams.for_engine("mujoco")
    )
    assert isinstance(b, MujocoBackend) and b.params.wheel_separation == 2.08
    assert PhysicsParams.for_engine("pybullet") == PhysicsParams()


def test_straight_run_matches_the_kinematic_model():
    kin = KinematicBackend(C)
    start = Pose(10.0, 12.0, 0.3)
    kin.reset(start, FAR_GUARD)
    with mujoco() as b:
        b.reset(start, FAR_GUARD)
        for _ in range(500):
            p = b.step(0.0, 0.0).truth.invader
            k = kin.step(0.0, 0.0).truth.invader
    assert math.hypot(p.x - k.x, p.y - k.y) * METRES_PER_UNIT < 0.05  # [m]
    assert abs(p.phi - k.phi) < 0.01  # [rad]


def test_the_shipped_multiplier_is_calibrated_within_5_percent():
    params = PhysicsParams.ideal(engine="mujoco")
    s = CALIBRATED_SEPARATION["mujoco"]
    for v in (0.35, 0.42):
        assert abs(measure_turn(v, 0.5, s, params).error) < 0.05
    # Uncalibrated, the skid-steer robot turns at about half the commanded rate.
    assert measure_turn(0.35, 0.5, 1.0, params).error < -0.3


def test_same_seed_same_game_bits_and_a_reset_world_is_a_fresh_one():
    params = PhysicsParams.for_engine("mujoco")
    a = ne_game(mujoco(params, seed=3))
    with mujoco(params, seed=3) as b:
        ne_game(b)  # a game before: the reset world must not remember it
        b.use_rng(np.random.default_rng(3))
        again = ne_game(b)
    assert np.array_equal(a.trajectory, again.trajectory, equal_nan=True)
    other = ne_game(mujoco(params, seed=4))
    assert not np.array_equal(a.trajectory[:, :2], other.trajectory[: len(a.trajectory), :2])


def test_the_ne_invader_is_captured_near_the_model_value():
    r = ne_game(mujoco())
    assert r.outcome == "captured"
    assert abs(r.payoff - 3.976) < 0.3


def test_a_wet_patch_makes_the_wheels_slip():
    # A hard turn on a 0.05-friction patch: the robot cannot follow the commanded curve.
    wet = (WetPatch(10.0, 8.0, 20.0, 16.0, friction=0.05),)
    dry = measure_turn(0.35, 0.5, 2.08, PhysicsParams.ideal(engine="mujoco"))
    slick = measure_turn(0.35, 0.5, 2.08, PhysicsParams.ideal(engine="mujoco", floor_friction=0.05))
    assert abs(slick.yaw_rate - dry.yaw_rate) > 0.05
    with mujoco(PhysicsParams.ideal(engine="mujoco", patches=wet)) as b:
        b.reset(Pose(15.0, 12.0, 0.0), FAR_GUARD)
        assert b.data.qpos[2] == pytest.approx(0.165 + 0.001)  # standing on the 1 mm film


def test_the_touch_rule_sees_the_chassis_meet():
    params = PhysicsParams.ideal(engine="mujoco", robot_contact="capture")
    with mujoco(params) as b:
        b.reset(Pose(10.0, 10.0, 0.0), Pose(13.0, 10.0, math.pi))
        touched = [b.step(0.0, 0.0).contact for _ in range(300)]
    assert any(touched)
    with mujoco() as b:  # the default: the chassis pass through each other
        b.reset(Pose(10.0, 10.0, 0.0), Pose(13.0, 10.0, math.pi))
        assert not any(b.step(0.0, 0.0).contact for _ in range(300))


def test_bad_choices_are_one_line_errors():
    with pytest.raises(ConfigError, match="engine"):
        PhysicsParams(engine="ode")
    with pytest.raises(ConfigError, match="gui"):
        robots_backend(C, PhysicsParams(engine="mujoco"), rng=np.random.default_rng(0), gui=True)
    with pytest.raises(ConfigError, match="engine: the team game"):
        make_team_backend(
            "physics", C, "2v2", rng=np.random.default_rng(0), params=PhysicsParams(engine="mujoco")
        )
    with pytest.raises(ConfigError, match="engine: PhysicsBackend runs PyBullet"):
        PhysicsBackend(C, PhysicsParams(engine="mujoco"), rng=np.random.default_rng(0))


def test_a_missing_mujoco_is_a_one_line_error(tmp_path):
    # A stand-in package that fails to import, first on the path: as if MuJoCo were absent.
    (tmp_path / "mujoco").mkdir()
    (tmp_path / "mujoco" / "__init__.py").write_text("raise ImportError('absent')\n")
    code = (
        "import sys; sys.path.insert(0, sys.argv[1]);"
        "from sim.physics.mujoco.world import import_mujoco\n"
        "try:\n    import_mujoco()\nexcept Exception as e:\n    print(e)"
    )
    out = subprocess.run(
        [sys.executable, "-c", code, str(tmp_path)], capture_output=True, text=True, check=True
    ).stdout
    assert out.strip() == "engine: mujoco is not installed (pip install '.[mujoco]')"


def test_the_cli_plays_on_mujoco(run_cli, tmp_path):
    code, out, _ = run_cli(
        ["play", "--backend", "physics", "--engine", "mujoco", "--out", tmp_path / "p", "--no-plot"]
    )
    assert code == 0 and "captured" in out
    code, _, err = run_cli(["play", "--engine", "mujoco", "--out", tmp_path / "q"])
    assert code == 2 and err.strip().endswith("--engine: only with --backend physics")


def test_a_study_cell_takes_the_engine_with_its_calibrated_drive():
    from learning.experiments.study.spec import cell_params, physics_params

    cell = cell_params({"engine": "mujoco"}, "cell")
    assert cell["wheel_separation"] == CALIBRATED_SEPARATION["mujoco"]
    assert physics_params(cell).engine == "mujoco"
    assert cell_params({}, "cell")["wheel_separation"] == CALIBRATED_SEPARATION["pybullet"]
    assert cell_params({"engine": "mujoco", "wheel_separation": 1.0}, "c")["wheel_separation"] == 1
    with pytest.raises(ConfigError, match="pybullet only"):
        cell_params({"engine": "mujoco", "teams": "2v2"}, "cell")
