"""The team game on the robots: 1v1 is the two-player game, determinism, holding, the touch rule."""

import math
import subprocess
import sys

import numpy as np
import pytest

from sim.core.config import METRES_PER_UNIT, GameConfig
from sim.core.game import play_game
from sim.core.policies import FixedInvader, Guard, Pose
from sim.physics import PhysicsBackend, PhysicsParams, PhysicsTeamBackend, TrackerParams
from sim.registry import make_team_backend
from sim.team.backend import KinematicTeamBackend
from sim.team.game import play_team_game
from sim.team.rules import TeamConfig
from sim.util.validate import ConfigError

C = GameConfig()
SHORT = GameConfig(time_limit=8.0)
# Short 2v2 games: under the pass rule invader 0 is captured at step ~220 and invader 1 plays
# on to ~400; under the touch rule invader 1 starts touching guard 1 (captured at once) and
# invader 0 plays on: both see a finished invader held while the game goes on.
STARTS = ([(10.0, 10.0), (14.0, 8.0)], [(10.0, 15.0), (17.0, 10.0)])
OTHER = ([(9.0, 12.0), (12.0, 8.0, 1.0)], [(8.0, 17.0), (15.0, 11.0)])


def team_backend(params, teams=(2, 2), seed=0, config=SHORT, **kw):
    return PhysicsTeamBackend(config, params, teams=teams, rng=np.random.default_rng(seed), **kw)


def play(backend, starts=STARTS, invaders="ne", guards="optimal"):
    team = TeamConfig(f"{len(starts[0])}v{len(starts[1])}", *starts, backend.config)
    return play_team_game(team, invaders, guards, backend=backend)


@pytest.mark.parametrize(
    "rule, tracker_filter", [("pass", "none"), ("capture", "none"), ("pass", "kalman")]
)
def test_1v1_is_the_two_player_game_on_the_robots_to_the_bit(rule, tracker_filter):
    # Default lab: start jitter, tracker noise and latency all drawn, in the same order.
    params = PhysicsParams(robot_contact=rule, tracker=TrackerParams(filter=tracker_filter))
    with PhysicsBackend(C, params, rng=np.random.default_rng(7)) as b:
        ref = play_game(
            b, FixedInvader(C, "ne"), Guard(C, "optimal"), Pose(5.0, 5.0, 0.0), Pose(5.0, 25.0, 0.0)
        )
    with team_backend(params, (1, 1), seed=7, config=C) as tb:
        rec = play_team_game(TeamConfig("1v1"), "ne", "optimal", backend=tb)
    assert rec.game_record() == ref  # trajectory, outcome, payoff, steps: every bit


def test_same_seed_same_game_to_the_bit():
    params = PhysicsParams()  # tracker noise, latency and start jitter all on
    with team_backend(params, seed=3) as a, team_backend(params, seed=3) as b:
        ra, rb = play(a), play(b)
    assert ra.trajectory.tobytes() == rb.trajectory.tobytes() and ra.outcomes == rb.outcomes
    with team_backend(params, seed=4) as c:
        assert play(c).trajectory.tobytes() != ra.trajectory.tobytes()


@pytest.mark.parametrize("rule", ["pass", "capture"])
def test_a_restored_world_gives_the_bits_of_a_fresh_one_whatever_came_before(rule):
    params = PhysicsParams(robot_contact=rule)
    restored, fresh = team_backend(params, seed=1), team_backend(params, seed=1, rebuild=True)
    with restored, fresh:
        first = play(restored, OTHER)
        again = play(restored)  # after a game, on the restored snapshot
        play(fresh, OTHER)
        reference = play(fresh)  # the same draws, on a world built anew
    assert again.trajectory.tobytes() == reference.trajectory.tobytes()
    assert first.outcomes and len(set(again.invader_steps)) == 2  # one invader held a while


def test_a_finished_invader_is_held_where_it_finished():
    with team_backend(PhysicsParams.ideal(), seed=0) as b:
        record = play(b)
        body = b.world.invaders[0]
        finished = record.invader_steps[0]
        assert record.outcomes[0] == "captured" and finished < record.steps
        held = record.trajectory[finished:, 0:3]
        assert (held == held[0]).all()  # not a bit of drift for the rest of the game
        assert np.isnan(record.trajectory[finished:, 12]).all()  # no more commands
        (x, y, _), _ = b.pb.getBasePositionAndOrientation(body, physicsClientId=b.client)
        assert (x / METRES_PER_UNIT, y / METRES_PER_UNIT) == pytest.approx(held[0, :2], abs=1e-9)
        linear, angular = b.pb.getBaseVelocity(body, physicsClientId=b.client)
        assert max(map(abs, (*linear, *angular))) == 0.0  # at rest


def test_held_only_when_not_playing_and_the_others_move_on():
    with team_backend(PhysicsParams.ideal(), seed=0) as b:
        b.reset(np.array([[5.0, 5.0, 0.0], [9.0, 5.0, 0.0]]), np.array([[5.0, 25.0, 0.0]] * 2))
        both = np.array([True, True])
        for _ in range(50):  # both invaders under way at full speed
            obs = b.step(np.zeros(2), np.zeros(2), both)
        stopped, x0 = obs.invaders[1].copy(), obs.invaders[0, 0]
        for _ in range(50):
            obs = b.step(np.zeros(2), np.zeros(2), np.array([True, False]))
        assert obs.invaders[1].tolist() == stopped.tolist()
        assert obs.invaders[0, 0] - x0 == pytest.approx(50 * C.invader_speed * C.dt, rel=0.05)


def nose_to_nose_2v1():
    # Invader 0 and the guard 1.2 m apart, closing at 0.77 m/s: the bodies touch while the
    # centres are ~3.6 units apart; invader 1 far off plays on.
    d = 1.2 / METRES_PER_UNIT
    return [(13.0, 15.0, 0.0), (3.0, 3.0, 0.0)], [(13.0 + d, 15.0, math.pi)]


def test_under_the_touch_rule_an_invader_guard_touch_is_a_capture():
    params = PhysicsParams.ideal(robot_contact="capture")
    with team_backend(params, (2, 1)) as b:
        record = play(b, nose_to_nose_2v1(), "straight", "irrational")
    k = record.invader_steps[0]
    assert record.outcomes[0] == "captured" and record.invader_steps[1] > k
    row = record.trajectory[k]
    assert math.hypot(row[0] - row[6], row[1] - row[7]) > C.capture_distance + 1.0
    with team_backend(PhysicsParams.ideal(), (2, 1)) as b:  # the pass rule: centres decide
        passed = play(b, nose_to_nose_2v1(), "straight", "irrational")
    row = passed.trajectory[passed.invader_steps[0]]
    assert passed.outcomes[0] == "captured"
    assert math.hypot(row[0] - row[6], row[1] - row[7]) <= C.capture_distance


def test_contact_is_reported_per_invader_and_never_under_the_pass_rule():
    starts, guards = nose_to_nose_2v1()
    for rule in ("capture", "pass"):
        with team_backend(PhysicsParams.ideal(robot_contact=rule), (2, 1)) as b:
            b.reset(np.array(starts), np.array(guards))
            touched = np.zeros(2, dtype=bool)
            for _ in range(60):
                touched |= b.step(np.zeros(2), np.zeros(1), np.array([True, True])).contact
        assert touched.tolist() == ([True, False] if rule == "capture" else [False, False])


def test_under_the_touch_rule_a_held_invader_no_longer_collides_until_the_next_game():
    starts, guards = nose_to_nose_2v1()
    with team_backend(PhysicsParams.ideal(robot_contact="capture"), (2, 1)) as b:
        for game in range(2):
            b.reset(np.array(starts), np.array(guards))
            contact = False
            for _ in range(60):
                contact = b.step(np.zeros(2), np.zeros(1), np.array([True, True])).contact[0]
                if contact:
                    break
            assert contact, game  # the touch rule holds again in the next game
            for _ in range(500):  # the guard drives straight on, through the held invader
                obs = b.step(np.zeros(2), np.zeros(1), np.array([False, True]))
            assert obs.guards[0, 0] < obs.invaders[0, 0] - 2.0


def test_factory_builds_both_team_backends_and_refuses_bad_input():
    kin = make_team_backend("kinematic", C, "2v3")
    assert isinstance(kin, KinematicTeamBackend)
    with make_team_backend("physics", C, (2, 3), rng=np.random.default_rng(0)) as b:
        assert isinstance(b, PhysicsTeamBackend)
        with pytest.raises(ValueError, match="plays 2v3, got 1 invaders and 3 guards"):
            b.reset(np.zeros((1, 3)), np.zeros((3, 3)))
        b.reset(*TeamConfig("2v3").start_arrays())
        assert len(b.world.invaders) == 2 and len({*b.world.invaders, *b.world.guards}) == 5
    with pytest.raises(ConfigError, match="rng: the physics team backend needs"):
        make_team_backend("physics", C, "2v2")
    with pytest.raises(ConfigError, match="backend"):
        make_team_backend("mujoco", C, "2v2")
    with pytest.raises(ConfigError, match="teams: must be NvM"):
        make_team_backend("physics", C, "9v1", rng=np.random.default_rng(0))
    with pytest.raises(RuntimeError, match="before reset"):
        team_backend(PhysicsParams.ideal()).step(np.zeros(2), np.zeros(2), np.ones(2, bool))


def test_building_a_kinematic_team_backend_does_not_import_pybullet():
    code = (
        "import sys; from sim.registry import make_team_backend; "
        "make_team_backend('kinematic', None, '2v2'); print('pybullet' in sys.modules)"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"
