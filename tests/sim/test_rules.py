"""Termination order, payoff and the time limit (docs/rules.md §1)."""

import math

import pytest

from sim.core.backend import KinematicBackend
from sim.core.config import GameConfig
from sim.core.game import play_game
from sim.core.policies import FixedInvader, Guard, Pose
from sim.core.rules import CAPTURED, REACHED, RUNNING, TIMEOUT, outcome_after_step, payoff
from sim.util.validate import ConfigError

P = GameConfig().kernel()


def test_capture_takes_precedence_over_reaching():
    # Invader inside the territory and the guard within capture distance: captured.
    assert outcome_after_step(19.0, 15.0, 20.0, 16.0, 10, False, P) == CAPTURED


def test_reaching():
    assert outcome_after_step(18.0, 15.0, 5.0, 5.0, 10, False, P) == REACHED


def test_boundaries_are_inclusive():
    assert outcome_after_step(10.0, 10.0, 12.0, 10.0, 1, False, P) == CAPTURED
    assert outcome_after_step(18.0, 15.0, 1.0, 1.0, 1, False, P) == REACHED
    assert outcome_after_step(10.0, 10.0, 12.0000001, 10.0, 1, False, P) == RUNNING


def test_contact_counts_as_capture():
    assert outcome_after_step(5.0, 5.0, 25.0, 25.0, 1, True, P) == CAPTURED


def test_timeout_only_at_the_limit():
    assert outcome_after_step(5.0, 5.0, 25.0, 25.0, P.max_steps - 1, False, P) == RUNNING
    assert outcome_after_step(5.0, 5.0, 25.0, 25.0, P.max_steps, False, P) == TIMEOUT


def test_payoff_is_the_distance_to_the_territory_centre():
    assert payoff(23.0, 19.0, P) == 5.0


def test_time_limit_ends_a_game():
    # A 3 s limit: the NE invader cannot get anywhere near in that time.
    config = GameConfig(time_limit=3.0)
    rec = play_game(
        KinematicBackend(config),
        FixedInvader(config, "ne"),
        Guard(config, "optimal"),
        Pose(5, 5, 0),
        Pose(5, 25, 0),
    )
    assert rec.outcome == "timeout"
    assert rec.steps == 300
    assert rec.duration_s == pytest.approx(3.0)
    final = rec.trajectory[-1]
    assert rec.payoff == math.dist(final[:2], (20.0, 15.0))


@pytest.mark.parametrize("field", ["dt", "arena", "time_limit", "capture_distance"])
def test_config_rejects_non_positive(field):
    with pytest.raises(ConfigError, match=field):
        GameConfig(**{field: 0.0})


def test_config_rejects_a_slower_guard():
    with pytest.raises(ConfigError, match="guard_speed"):
        GameConfig(guard_speed=1.0)


def test_default_speeds_are_the_lab_speeds_in_units():
    c = GameConfig()
    assert c.invader_speed == pytest.approx(1.26506, abs=1e-5)
    assert c.guard_speed == pytest.approx(1.51807, abs=1e-5)
    assert c.speed_ratio == pytest.approx(1.2)
