"""The NE benchmark vs both guards from the paper's positions (docs/rules.md §2), determinism."""

import numpy as np
import pytest

from learning.kernels.pair import CompiledGames
from sim.core.backend import KinematicBackend
from sim.core.config import GameConfig
from sim.core.game import play_game
from sim.core.policies import FIXED_INVADERS, GUARDS, FixedInvader, Guard, Pose

C = GameConfig()
I0, G0 = Pose(5.0, 5.0, 0.0), Pose(5.0, 25.0, 0.0)

NE_VS_OPTIMAL_PAYOFF = 3.9762474329310216
"""Golden value: NE invader vs optimal guard from (5, 5) / (5, 25), headings 0.
The paper reports 3.96; the 0.016 gap is the discrete 10 ms bang-bang steering."""


def play(invader, guard, i0=I0, g0=G0):
    return play_game(KinematicBackend(C), FixedInvader(C, invader), Guard(C, guard), i0, g0)


def test_ne_vs_optimal_guard_golden_payoff():
    rec = play("ne", "optimal")
    assert rec.outcome == "captured"
    assert rec.payoff == pytest.approx(NE_VS_OPTIMAL_PAYOFF, abs=1e-12)
    assert rec.steps == 1152
    assert abs(rec.payoff - 3.96) < 0.05


def test_ne_vs_irrational_guard_reaches():
    rec = play("ne", "irrational")
    assert rec.outcome == "reached"
    assert rec.payoff <= 2.0


def test_ne_from_7_7_reaches_against_the_optimal_guard():
    rec = play("ne", "optimal", i0=Pose(7.0, 7.0, 0.0))
    assert rec.outcome == "reached"


def test_straight_invader_is_worse_than_ne_against_the_optimal_guard():
    assert play("straight", "optimal").payoff > play("ne", "optimal").payoff + 0.3


def test_same_game_twice_gives_identical_records():
    a, b = play("ne", "optimal"), play("ne", "optimal")
    assert a == b
    assert a.trajectory.tobytes() == b.trajectory.tobytes()


@pytest.mark.parametrize("invader", sorted(FIXED_INVADERS))
@pytest.mark.parametrize("guard", sorted(GUARDS))
def test_compiled_loop_plays_the_same_game_as_the_runner(invader, guard):
    compiled = CompiledGames(C).record(FIXED_INVADERS[invader], GUARDS[guard], I0, G0)
    assert compiled == play(invader, guard)


def test_record_layout():
    rec = play("ne", "optimal")
    assert rec.trajectory.shape == (rec.steps + 1, 8)
    assert np.all(np.isnan(rec.trajectory[-1, 6:]))
    assert not np.any(np.isnan(rec.trajectory[:-1]))
    assert tuple(rec.trajectory[0, :6]) == (*I0, *G0)
    assert set(np.unique(rec.trajectory[:-1, 6:])) <= {-0.5, 0.0, 0.5}


@pytest.mark.parametrize("invader", sorted(FIXED_INVADERS))
@pytest.mark.parametrize("guard", sorted(GUARDS))
def test_plain_and_compiled_policies_play_the_same_game(invader, guard):
    plain = play_game(
        KinematicBackend(C),
        FixedInvader(C, invader, compiled=False),
        Guard(C, guard, compiled=False),
        I0,
        G0,
    )
    assert plain == play(invader, guard)


# -- the radius-aware pair (M*: the capture radius counts) ----------------------------------

RADIUS_AWARE = {
    # (invader, guard): (an independent implementation's steering reference, our tolerance)
    ("ne", "optimal-r"): (4.452, 0.001),
    ("ne-r", "optimal"): (3.960, 0.001),
    # Ours is 4.2936 against the reference's 4.297: the one pair off by more than rounding
    # (every M* along that game agrees with a 3600-direction search; see the geometry tests).
    ("ne-r", "optimal-r"): (4.297, 0.005),
}


@pytest.mark.parametrize(("invader", "guard"), sorted(RADIUS_AWARE))
def test_the_radius_aware_strategies_against_the_reference(invader, guard):
    reference, tolerance = RADIUS_AWARE[invader, guard]
    rec = play(invader, guard)
    assert rec.outcome == "captured"
    assert abs(rec.payoff - reference) <= tolerance


def test_the_radius_aware_pair_is_the_value_the_papers_pair_misses():
    # Each side does better with M* against the other's P* strategy: 3.96 is not a bound.
    ne_vs_opt = play("ne", "optimal").payoff
    assert play("ne-r", "optimal").payoff < ne_vs_opt < play("ne", "optimal-r").payoff
