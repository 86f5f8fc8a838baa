"""The motion-capture stand-in: noise statistics, latency, determinism, bad settings."""

import numpy as np
import pytest

from sim.physics.tracker import Tracker, TrackerParams
from sim.util.validate import ConfigError

POSE = (1.0, 2.0, 0.5, 3.0, 4.0, -1.0)


def test_noise_has_the_configured_mean_and_spread():
    params = TrackerParams(position_noise=0.01, heading_noise=0.02, latency=0)
    tracker = Tracker(params, np.random.default_rng(1))
    tracker.reset(POSE)
    samples = np.array([tracker.sample(POSE) for _ in range(20000)]) - np.array(POSE)
    # Standard error of a 20000-sample std is about 0.5 %; allow 3 %.
    assert samples[:, [0, 1, 3, 4]].std(axis=0) == pytest.approx([0.01] * 4, rel=0.03)
    assert samples[:, [2, 5]].std(axis=0) == pytest.approx([0.02] * 2, rel=0.03)
    assert np.abs(samples.mean(axis=0)).max() < 4 * 0.02 / np.sqrt(20000)
    # Independent coordinates and periods.
    assert abs(np.corrcoef(samples[:, 0], samples[:, 1])[0, 1]) < 0.03
    assert abs(np.corrcoef(samples[:-1, 0], samples[1:, 0])[0, 1]) < 0.03


@pytest.mark.parametrize("latency", [0, 1, 3])
def test_latency_delays_samples_by_whole_periods(latency):
    tracker = Tracker(TrackerParams(0.0, 0.0, latency), np.random.default_rng(0))
    start = tuple(float(v) for v in range(6))
    assert tracker.reset(start) == start  # the robots stood there before the game
    truth = [tuple(float(k + 10 * j) for j in range(6)) for k in range(1, 20)]
    seen = [tracker.sample(t) for t in truth]
    for k, s in enumerate(seen):
        assert s == (truth[k - latency] if k >= latency else start)


def test_same_seed_same_noise_and_zero_noise_uses_no_randomness():
    params = TrackerParams(0.003, 0.01, 2)
    a, b = Tracker(params, np.random.default_rng(7)), Tracker(params, np.random.default_rng(7))
    a.reset(POSE), b.reset(POSE)
    assert [a.sample(POSE) for _ in range(2000)] == [b.sample(POSE) for _ in range(2000)]
    rng = np.random.default_rng(3)
    state = rng.bit_generator.state
    quiet = Tracker(TrackerParams(0.0, 0.0, 1), rng)
    quiet.reset(POSE)
    for _ in range(100):
        assert quiet.sample(POSE) == POSE
    assert rng.bit_generator.state == state


@pytest.mark.parametrize(
    ("changes", "field"),
    [
        ({"position_noise": -0.001}, "tracker.position_noise"),
        ({"heading_noise": float("nan")}, "tracker.heading_noise"),
        ({"latency": -1}, "tracker.latency"),
        ({"latency": 1.5}, "tracker.latency"),
        ({"latency": 1000}, "tracker.latency"),
    ],
)
def test_bad_tracker_settings_name_the_field(changes, field):
    with pytest.raises(ConfigError, match=field):
        TrackerParams(**changes)
