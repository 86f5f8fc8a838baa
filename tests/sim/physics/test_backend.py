"""The physics backend: kinematic agreement, walls, contact, determinism, tracker, bad input."""

import math
import subprocess
import sys

import numpy as np
import pytest

from sim.core.backend import KinematicBackend
from sim.core.config import METRES_PER_UNIT, GameConfig
from sim.core.game import play_game
from sim.core.policies import FixedInvader, Guard, Pose
from sim.physics import (
    DEFAULT_WHEEL_SEPARATION,
    UNCALIBRATED_WHEEL_SEPARATION,
    PhysicsBackend,
    PhysicsParams,
    WetPatch,
)
from sim.physics.calibration import measure_turn
from sim.physics.drive import wheel_speeds
from sim.physics.tracker import TrackerParams
from sim.util.validate import ConfigError

C = GameConfig()
I0, G0 = Pose(5.0, 5.0, 0.0), Pose(5.0, 25.0, 0.0)
FAR_GUARD = Pose(3.0, 27.0, math.pi / 2)  # drives into the top wall, out of the way


def backend(params=None, seed=0, **kw):
    return PhysicsBackend(C, params or PhysicsParams.ideal(), rng=np.random.default_rng(seed), **kw)


def drive_both(params, start, omega, steps):
    """Physics and kinematic invader poses after ``steps`` periods of ``omega`` [units, rad]."""
    kin = KinematicBackend(C)
    kin.reset(start, FAR_GUARD)
    with backend(params) as phys:
        phys.reset(start, FAR_GUARD)
        for _ in range(steps):
            p = phys.step(omega, 0.0).truth.invader
            k = kin.step(omega, 0.0).truth.invader
    return p, k


# -- cross-backend: the two models of the same robot stay close -------------------------------


def test_straight_run_matches_the_kinematic_model():
    # 5 s at 0.35 m/s: the physics robot only lags by its start-up (about 0.2 s to full speed).
    p, k = drive_both(PhysicsParams.ideal(), Pose(10.0, 12.0, 0.3), 0.0, 500)
    assert math.hypot(p.x - k.x, p.y - k.y) * METRES_PER_UNIT < 0.05  # [m]
    assert abs(p.phi - k.phi) < 0.01  # [rad]


@pytest.mark.parametrize("omega", [0.5, -0.5])
def test_constant_turn_matches_the_kinematic_model_after_calibration(omega):
    # 4 s at +-0.5 rad/s is a 2 rad turn. Skid-steer turns run a little wide (the centre
    # moves about 8 % faster in a turn), hence the looser position tolerance.
    p, k = drive_both(PhysicsParams.ideal(), Pose(15.0, 15.0, 0.0), omega, 400)
    assert abs(p.phi - k.phi) < 0.1  # [rad], 5 % of the turn
    assert math.hypot(p.x - k.x, p.y - k.y) * METRES_PER_UNIT < 0.15  # [m]


def test_uncalibrated_drive_turns_far_too_slowly():
    params = PhysicsParams.ideal(wheel_separation=UNCALIBRATED_WHEEL_SEPARATION)
    p, k = drive_both(params, Pose(15.0, 15.0, 0.0), 0.5, 400)
    assert k.phi - p.phi > 0.8  # about half the commanded turn


def test_shipped_multiplier_is_within_5_percent_at_both_speeds():
    params = PhysicsParams.ideal()
    assert params.wheel_separation == DEFAULT_WHEEL_SEPARATION
    for speed in (0.35, 0.42):
        m = measure_turn(speed, 0.5, DEFAULT_WHEEL_SEPARATION, params)
        assert abs(m.error) < 0.05, (speed, m.yaw_rate)


def test_wheel_speeds_are_differential_drive_inverse_kinematics():
    left, right = wheel_speeds(0.4, 0.5, 0.165, 0.555, 2.0, 100.0)
    assert left == pytest.approx((0.4 - 0.5 * 2.0 * 0.555 / 2) / 0.165)
    assert right == pytest.approx((0.4 + 0.5 * 2.0 * 0.555 / 2) / 0.165)
    # Over the limit both scale together, keeping the curvature.
    left, right = wheel_speeds(2.0, 1.0, 0.165, 0.555, 2.0, 6.0)
    assert max(abs(left), abs(right)) == pytest.approx(6.0)
    assert right / left == pytest.approx((2.0 + 0.555) / (2.0 - 0.555))


# -- arena -------------------------------------------------------------------------------------


def test_robot_driven_into_a_wall_stays_inside_the_arena():
    with backend() as b:
        b.reset(Pose(26.0, 15.0, 0.2), FAR_GUARD)
        xs = []
        for _ in range(1000):  # 10 s, reaching the wall after about 3 s
            t = b.step(0.0, 0.0).truth.invader
            xs.append(t.x)
        pb = b.pb
        z = pb.getBasePositionAndOrientation(b.world.invader, physicsClientId=b.client)[0][2]
    half_length = 0.99 / 2 / METRES_PER_UNIT  # [units]
    assert max(xs) <= C.arena - half_length + 0.05
    assert max(xs) > C.arena - half_length - 0.5  # it did reach the wall
    assert abs(z - 0.165) < 0.01  # still on its wheels, not climbing or tipping


def test_wet_patch_is_slippery_and_the_floor_friction_is_set():
    patch = WetPatch(10.0, 10.0, 20.0, 20.0, friction=0.1)
    with backend(PhysicsParams.ideal(floor_friction=0.7, patches=(patch,))) as b:
        b.reset(Pose(15.0, 15.0, 0.0), FAR_GUARD)
        pb, w = b.pb, b.world
        assert pb.getDynamicsInfo(w.floor, -1, physicsClientId=b.client)[1] == pytest.approx(0.7)
        assert pb.getDynamicsInfo(w.patches[0], -1, physicsClientId=b.client)[1] == pytest.approx(
            0.1
        )
        # On the film, the patch carries the robot; the floor 1 mm below carries nothing.
        load = {w.floor: 0.0, w.patches[0]: 0.0}
        for k in range(150):
            b.step(0.0, 0.0)
            for c in pb.getContactPoints(bodyA=w.invader, physicsClientId=b.client):
                load[c[2]] += c[9] / 50 if k >= 100 else 0.0  # mean over 1-1.5 s
        assert load[w.floor] == 0.0
        assert load[w.patches[0]] == pytest.approx(50.0 * 9.81, rel=0.05)
    # Low traction: at full torque the wheels spin up and slip, and the robot starts slower.
    dry = measure_start(PhysicsParams.ideal())
    wet = measure_start(PhysicsParams.ideal(patches=(patch,)))
    assert wet < 0.8 * dry


def measure_start(params):
    """Distance covered in the first 0.2 s from rest [units]."""
    with backend(params) as b:
        b.reset(Pose(15.0, 15.0, 0.0), FAR_GUARD)
        for _ in range(20):
            t = b.step(0.0, 0.0).truth.invader
    return t.x - 15.0


# -- rules: the centre-distance rule by default, the touch rule as an option -------------------


def nose_to_nose():
    # 1.2 m apart, closing at 0.77 m/s: the bodies (0.99 m long) touch while the centres are
    # still ~3.6 units apart, well beyond the 2-unit capture distance.
    return Pose(13.0, 15.0, 0.0), Pose(13.0 + 1.2 / METRES_PER_UNIT, 15.0, math.pi)


def test_under_the_touch_rule_robot_contact_counts_as_capture():
    with backend(PhysicsParams.ideal(robot_contact="capture")) as b:
        record = play_game(b, FixedInvader(C, "straight"), Guard(C, "irrational"), *nose_to_nose())
    assert record.outcome == "captured"
    final = record.trajectory[-1]
    assert math.hypot(final[0] - final[3], final[1] - final[4]) > C.capture_distance + 1.0


def test_by_default_capture_is_the_centre_distance_rule_alone():
    b = backend()
    assert b.params.robot_contact == "pass"

    def no_query():
        raise AssertionError("a contact query ran under the pass rule")

    b._touching = no_query  # under the pass rule the contact query never runs
    with b:
        record = play_game(b, FixedInvader(C, "straight"), Guard(C, "irrational"), *nose_to_nose())
    assert record.outcome == "captured"
    final = record.trajectory[-1]
    closing = (C.invader_speed + C.guard_speed) * C.dt  # one step's approach [units]
    d = math.hypot(final[0] - final[3], final[1] - final[4])
    assert C.capture_distance - closing <= d <= C.capture_distance


@pytest.mark.parametrize("rule", ["pass", "capture"])
def test_the_chassis_pass_through_each_other_only_under_the_pass_rule(rule):
    # Driven straight at each other for 5 s, with no referee: under the pass rule both robots
    # keep their speed and swap sides; under the touch rule the bodies collide and stop short.
    start_i, start_g = nose_to_nose()
    with backend(PhysicsParams.ideal(robot_contact=rule)) as b:
        b.reset(start_i, start_g)
        for _ in range(500):
            obs = b.step(0.0, 0.0)
    i, g = obs.truth
    if rule == "pass":
        assert i.x > start_g.x and g.x < start_i.x
        assert obs.contact is False
    else:
        assert i.x < g.x


# -- determinism and the tracker -----------------------------------------------------------------


def play_ne(b, guard="optimal"):
    return play_game(b, FixedInvader(C, "ne"), Guard(C, guard), I0, G0)


def test_same_seed_same_game_to_the_bit():
    params = PhysicsParams()  # defaults: tracker noise, latency and start jitter all on
    with backend(params, seed=11) as a, backend(params, seed=11) as b:
        ra, rb = play_ne(a), play_ne(b)
    assert ra.payoff == rb.payoff
    assert ra.trajectory.tobytes() == rb.trajectory.tobytes()
    with backend(params, seed=12) as c:
        assert play_ne(c).payoff != ra.payoff  # other jitter and noise, another game


def test_reset_rebuilds_the_world_completely():
    with backend() as b:  # no randomness: the second game must repeat the first exactly
        first, second = play_ne(b, "irrational"), play_ne(b, "irrational")
    assert first.trajectory.tobytes() == second.trajectory.tobytes()


@pytest.mark.parametrize("rule", ["pass", "capture"])
def test_a_restored_world_gives_the_bits_of_a_fresh_one_whatever_came_before(rule):
    # One start on a wet patch (the robot stands on its film), one ending in capture (by body
    # contact under the touch rule).
    params = PhysicsParams.ideal(patches=(WetPatch(3.0, 3.0, 8.0, 8.0, 0.3),), robot_contact=rule)
    starts = [(I0, G0), (Pose(7.0, 7.0, 0.4), Pose(8.0, 12.0, -1.5)), (I0, Pose(9.0, 12.0, -2.0))]

    def games(b, order):
        ne, optimal = FixedInvader(C, "ne"), Guard(C, "optimal")
        return [(k, play_game(b, ne, optimal, *starts[k])) for k in order]

    with backend(params) as restored, backend(params, rebuild=True) as fresh:
        again = games(restored, [0, 1, 2, 1, 0])
        reference = dict(games(fresh, [2, 1, 0]))
    assert reference[2].outcome == "captured"
    for k, record in again:
        assert record.trajectory.tobytes() == reference[k].trajectory.tobytes(), k


def test_players_see_the_tracker_and_the_rules_see_the_truth():
    params = PhysicsParams.ideal(
        tracker=TrackerParams(position_noise=0.0, heading_noise=0.0, latency=3)
    )
    with backend(params) as b:
        obs = b.reset(I0, G0)
        truths = [obs.truth]
        for _ in range(30):
            obs = b.step(0.5, -0.5)
            truths.append(obs.truth)
            assert obs.seen == truths[max(0, len(truths) - 1 - 3)]
    noisy = PhysicsParams.ideal(
        tracker=TrackerParams(position_noise=0.01, heading_noise=0.0, latency=0)
    )
    with backend(noisy) as b:
        b.reset(I0, G0)
        obs = b.step(0.0, 0.0)
        offset = math.hypot(
            obs.seen.invader.x - obs.truth.invader.x, obs.seen.invader.y - obs.truth.invader.y
        )
        assert 0.0 < offset * METRES_PER_UNIT < 0.06


def test_start_jitter_moves_the_start_a_little():
    params = PhysicsParams.ideal(start_position_jitter=0.02, start_heading_jitter=0.02)
    with backend(params, seed=5) as b:
        start = b.reset(I0, G0).truth
    dx = [(start.invader.x - I0.x) * METRES_PER_UNIT, (start.guard.y - G0.y) * METRES_PER_UNIT]
    assert 0.0 < max(abs(d) for d in dx) < 0.1  # [m]
    assert 0.0 < abs(start.invader.phi - I0.phi) < 0.1


# -- bad input ---------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("make", "field"),
    [
        (lambda: PhysicsParams(floor_friction=-0.1), "floor_friction"),
        (lambda: PhysicsParams(floor_friction=float("inf")), "floor_friction"),
        (lambda: PhysicsParams(substeps=0), "substeps"),
        (lambda: PhysicsParams(substeps=2.0), "substeps"),
        (lambda: PhysicsParams(wheel_separation=0.0), "wheel_separation"),
        (lambda: PhysicsParams(start_position_jitter=-1.0), "start_position_jitter"),
        (lambda: PhysicsParams(solver_iterations=0), "solver_iterations"),
        (lambda: PhysicsParams(tracker=TrackerParams(position_noise=-0.01)), "position_noise"),
        (lambda: WetPatch(5.0, 5.0, 4.0, 8.0), "x_min < x_max"),
        (lambda: WetPatch(5.0, 5.0, 6.0, 8.0, friction=-0.2), "patch.friction"),
    ],
)
def test_bad_physics_parameters_name_the_field(make, field):
    with pytest.raises(ConfigError, match=field):
        make()


def test_patch_outside_the_arena_is_rejected():
    with pytest.raises(ConfigError, match="inside the arena"):
        backend(PhysicsParams(patches=(WetPatch(25.0, 25.0, 31.0, 28.0),)))


def test_missing_urdf_is_a_config_error(tmp_path):
    with pytest.raises(ConfigError, match="no such file"):
        backend(urdf=tmp_path / "missing.urdf")


def test_rng_must_be_a_generator():
    with pytest.raises(TypeError, match="Generator"):
        PhysicsBackend(C, PhysicsParams(), rng=42)


def test_step_before_reset_is_an_error():
    with backend() as b, pytest.raises(RuntimeError, match="before reset"):
        b.step(0.0, 0.0)


def test_importing_pybullet_keeps_stdout_and_stderr_clean():
    code = "from sim.physics.pybullet.world import import_pybullet; import_pybullet(); print('ok')"
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert done.stdout == "ok\n"
    assert "build time" not in done.stderr
