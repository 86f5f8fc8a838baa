"""The state estimator between the tracker and the players: it converges, it is exact when
the fixes are, and it refuses settings it cannot use."""

import math

import numpy as np
import pytest

from sim.backends import make_backend
from sim.config import GameConfig
from sim.game import play_game
from sim.physics import PhysicsParams, TrackerParams
from sim.physics.estimator import PoseFilter, steady_gains
from sim.policies import FixedInvader, Guard, Pose
from sim.validate import ConfigError

DT = 0.01
SPEED = 0.35  # [m/s]


def drive(turn_rate: float, steps: int = 1500) -> np.ndarray:
    """True poses of a robot at SPEED turning at ``turn_rate`` [rad/s] from step 300 on."""
    x = y = phi = 0.0
    poses = []
    for k in range(steps):
        poses.append((x, y, phi))
        x += SPEED * math.cos(phi) * DT
        y += SPEED * math.sin(phi) * DT
        phi += turn_rate * DT if k >= 300 else 0.0
    return np.array(poses)


def track(truth: np.ndarray, sigma: float, latency: int, seed: int = 0):
    """Fixes of both robots (the same path twice) and the filter's estimates of them."""
    rng = np.random.default_rng(seed)
    both = np.hstack([truth, truth])
    late = np.vstack([np.repeat(both[:1], latency, axis=0), both[: len(both) - latency]])
    fixes = late + rng.standard_normal(both.shape) * np.array([sigma, sigma, 0.005] * 2)
    params = TrackerParams(position_noise=sigma, latency=latency, filter="kalman")
    f = PoseFilter(params, DT)
    estimates = [f.reset(tuple(fixes[0]))] + [f.update(tuple(z)) for z in fixes[1:]]
    return both, fixes, np.array(estimates)


def rms(a: np.ndarray) -> float:
    return float(np.sqrt(np.mean(a**2)))


@pytest.mark.parametrize("turn_rate", [0.0, 0.5])
@pytest.mark.parametrize("latency", [0, 5])
def test_the_estimate_converges_on_a_line_and_a_constant_turn(turn_rate, latency):
    truth, fixes, est = track(drive(turn_rate), sigma=0.02, latency=latency)
    settled = slice(200, None)  # after 2 s
    position_error = rms(est[settled][:, [0, 1, 3, 4]] - truth[settled][:, [0, 1, 3, 4]])
    raw_error = rms(fixes[settled][:, [0, 1, 3, 4]] - truth[settled][:, [0, 1, 3, 4]])
    assert position_error < 0.010 < raw_error  # under 1 cm from fixes 2 cm off (2.3 late)
    # What the reward differences: one step's move, 3.5 mm. The raw fixes' steps are off by
    # 28 mm; the estimate's by under 2.5 mm.
    step_error = rms(np.diff(est[settled][:, :2], axis=0) - np.diff(truth[settled][:, :2], axis=0))
    assert step_error < 0.0025
    heading_error = rms(est[settled][:, 2] - truth[settled][:, 2])
    assert heading_error < 0.01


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
    assert rms(seen - truth) < 0.06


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
