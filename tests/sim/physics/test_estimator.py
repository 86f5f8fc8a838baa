"""The state estimator between the tracker and the players: it converges, it is exact when
the fixes are, and it refuses settings it cannot use."""

import math

import numpy as np
import pytest

from sim.core.config import GameConfig
from sim.core.game import play_game
from sim.core.policies import FixedInvader, Guard, Pose
from sim.physics import PhysicsParams, TrackerParams
from sim.physics.estimator import steady_gains
from sim.registry import make_backend
from sim.util.validate import ConfigError

DT = 0.01


def _measure():
    # The script that prints the figures the docs quote: the test bounds the same numbers.
    from scripts.measure import estimator

    return estimator


@pytest.mark.parametrize("turn_rate", [0.0, 0.5])
@pytest.mark.parametrize("latency", [0, 5])
def test_the_estimate_converges_on_a_line_and_a_constant_turn(turn_rate, latency):
    e = _measure().errors(turn_rate, latency, sigma=0.02)
    # Under 1 cm from fixes 2 cm off (2.3 late).
    assert e["position"] < 0.010 < e["raw_position"]
    # What the reward differences: one step's move, 3.5 mm. The raw fixes' steps are off by
    # 28 mm; the estimate's by under 2.5 mm.
    assert e["step"] < 0.0025 < 0.025 < e["raw_step"]
    assert e["heading"] < 0.01


def test_gains_of_a_perfect_fix_and_of_no_motion():
    assert steady_gains(0.0, 0.5, DT) == (1.0, 1.0)
    assert steady_gains(0.02, 0.0, DT) == (0.0, 0.0)
    value, rate = steady_gains(0.02, 0.5, DT)
    assert 0.0 < rate < value < 1.0


def test_with_exact_fixes_the_filtered_game_is_the_raw_game_to_the_bit():
    game = GameConfig(time_limit=8.0)
    records = []
    for estimator in ("none", "kalman"):
        tracker = TrackerParams(position_noise=0.0, heading_noise=0.0, latency=0, filter=estimator)
        params = PhysicsParams.ideal(tracker=tracker)
        world = make_backend("physics", game, rng=np.random.default_rng(1), params=params)
        try:
            records.append(
                play_game(
                    world,
                    FixedInvader(game, "ne"),
                    Guard(game, "optimal"),
                    Pose(5.0, 5.0, 0.0),
                    Pose(5.0, 25.0, 0.0),
                )
            )
        finally:
            world.close()
    raw, filtered = records
    assert np.array_equal(raw.trajectory, filtered.trajectory, equal_nan=True)
    assert raw.payoff == filtered.payoff


def test_a_noisy_fix_is_seen_filtered_while_the_rules_see_the_truth():
    game = GameConfig(time_limit=3.0)
    tracker = TrackerParams(position_noise=0.05, filter="kalman")
    world = make_backend(
        "physics", game, rng=np.random.default_rng(2), params=PhysicsParams(tracker=tracker)
    )
    try:
        world.reset(Pose(5.0, 5.0, 0.0), Pose(5.0, 25.0, 0.0))
        steps = [world.step(0.0, 0.0) for _ in range(200)]
    finally:
        world.close()
    seen = np.array([o.seen.invader.x for o in steps[100:]])
    truth = np.array([o.truth.invader.x for o in steps[100:]])
    # 5 cm is 0.18 units: the estimate stays within a third of that of the truth.
    assert _measure().rms(seen - truth) < 0.06


@pytest.mark.parametrize(
    "changes, phrase",
    [
        ({"filter": "ukf"}, "tracker.filter: must be one of none, kalman"),
        ({"filter_acceleration": -1.0}, "tracker.filter_acceleration: must lie in"),
        ({"filter_acceleration": math.nan}, "tracker.filter_acceleration: must be a number"),
        ({"filter_turn_acceleration": math.inf}, "filter_turn_acceleration: must be a number"),
        ({"filter_position_noise": -0.01}, "tracker.filter_position_noise: must lie in"),
        ({"filter_heading_noise": "a"}, "tracker.filter_heading_noise: must be a number"),
    ],
)
def test_a_filter_setting_it_cannot_use_is_refused(changes, phrase):
    with pytest.raises(ConfigError, match=phrase):
        TrackerParams(**changes)
