"""The learning guard: its inputs and reward by hand, and compiled loop = per-step form."""

import math

import numpy as np
import pytest

from learning.facl import ACInvader, FACLConfig
from learning.fql import FQLConfig, FQLInvader
from learning.fuzzy import default_rule_base
from learning.guard import FRAMES, ACGuard, FQLGuard
from learning.kernels.guard import LEARNING_INVADER, PairGames
from learning.kernels.pair import CompiledGames
from sim.core.backend import KinematicBackend
from sim.core.config import GameConfig
from sim.core.game import play_game
from sim.core.geometry import AIM_RADIUS_AWARE, AIM_TERRITORY, aim_point, distance, heading_to
from sim.core.inputs import guard_aimed_inputs, guard_inputs, guard_reward, position_reward
from sim.core.policies import (
    FIXED_INVADERS,
    GUARD_IRRATIONAL,
    GUARDS,
    INVADER_NE,
    FixedInvader,
    Pose,
)

C = GameConfig()
RB = default_rule_base()
I0, G0 = Pose(8.0, 10.0, 0.0), Pose(3.0, 24.0, 0.0)
G_NEAR = Pose(14.0, 14.0, 0.0)


def test_guard_inputs_by_hand():
    theta, e1, e2 = guard_inputs(5.0, 5.0, 5.0, 25.0, 20.0, 15.0, 20.0)
    assert theta == pytest.approx(2 * math.pi - math.atan2(10.0, 15.0))
    assert (e1, e2) == (0.0, -20.0)
    # The invader's offset from the guard is clipped to [-20, 20].
    theta, e1, e2 = guard_inputs(0.0, 0.0, 25.0, 30.0, 20.0, 15.0, 20.0)
    assert theta == pytest.approx(math.pi + math.atan2(15.0, 5.0))
    assert (e1, e2) == (-20.0, -20.0)
    theta, e1, e2 = guard_inputs(22.0, 13.0, 20.0, 10.0, 20.0, 15.0, 20.0)
    assert theta == pytest.approx(math.pi / 2)
    assert (e1, e2) == (2.0, 3.0)


def test_guard_aimed_inputs_look_from_the_guard_at_the_pairs_point():
    p = C.kernel()
    rng = np.random.default_rng(3)
    for ix, iy, gx, gy in rng.uniform(0, 30, (200, 4)):
        # Aimed at the territory they are the guard's own inputs, bit for bit.
        own = guard_inputs(ix, iy, gx, gy, p.territory_x, p.territory_y, 20.0)
        assert guard_aimed_inputs(AIM_TERRITORY, ix, iy, gx, gy, p, 20.0) == own
        # Aimed at M*: the guard's bearing to the M* of the invader against it (the point
        # optimal-r heads for), not to the M* of the players exchanged.
        theta, e1, e2 = guard_aimed_inputs(AIM_RADIUS_AWARE, ix, iy, gx, gy, p, 20.0)
        mx, my = aim_point(AIM_RADIUS_AWARE, ix, iy, gx, gy, p)
        assert math.isclose(math.cos(theta), math.cos(heading_to(gx, gy, mx, my)), abs_tol=1e-12)
        assert math.isclose(math.sin(theta), math.sin(heading_to(gx, gy, mx, my)), abs_tol=1e-12)
        assert (e1, e2) == own[1:]


def test_guard_reward_by_hand():
    # d_IT 10 -> 9 (the invader closes in: -2), d_IG 5 -> sqrt(17) (the guard closes in).
    r = -position_reward(10.0, 15.0, 10.0, 20.0, 11.0, 15.0, 10.0, 19.0, 20.0, 15.0, 2.0, 1.0)
    assert r == pytest.approx(2.0 * (9.0 - 10.0) + (5.0 - math.sqrt(17.0)))
    # The invader pushed away and the guard still: K times the distance gained.
    r = -position_reward(10.0, 15.0, 0.0, 0.0, 9.0, 15.0, 0.0, 0.0, 20.0, 15.0, 2.0, 1.0)
    assert r == pytest.approx(2.0 + 1.0 * (math.hypot(10, 15) - math.hypot(9, 15)))


def test_the_guard_is_paid_the_invaders_reward_negated_bit_for_bit():
    # The learners pay a guard -position_reward(...): the guard's own formula to the last bit
    # (IEEE subtraction is sign-symmetric), so one after_step serves both sides.
    rng = np.random.default_rng(0)
    for ix0, iy0, gx0, gy0, dx, dy, ex, ey, k, j in rng.uniform(0, 30, (2000, 10)):
        ix1, iy1, gx1, gy1 = ix0 + dx / 30, iy0 + dy / 30, gx0 + ex / 30, gy0 + ey / 30
        d = (
            distance(ix0, iy0, 20.0, 15.0),
            distance(ix1, iy1, 20.0, 15.0),
            distance(ix0, iy0, gx0, gy0),
            distance(ix1, iy1, gx1, gy1),
        )
        negated = -position_reward(ix0, iy0, gx0, gy0, ix1, iy1, gx1, gy1, 20.0, 15.0, k, j)
        assert negated == guard_reward(*d, k, j)


def test_a_zero_actor_guard_is_the_irrational_guard():
    facl = FACLConfig(init="zero")
    actor, critic = facl.new_tables(RB)
    games = PairGames("facl", (facl.heading_sets, facl.heading_sets), C)
    rng = np.random.default_rng(0)
    *_, rec = games.play(INVADER_NE, I0, G0, (actor, critic), facl.greedy(), rng, record=True)
    ref = CompiledGames(C).record(INVADER_NE, GUARD_IRRATIONAL, I0, G0)
    assert rec == ref


@pytest.mark.parametrize("invader", ["ne", "ne-r", "straight"])
def test_a_zero_actor_in_the_radius_aware_frame_is_the_optimal_r_guard(invader):
    # The prior of the radius-aware frame: a zero actor heads for M* every step, so its game
    # is the optimal-r guard's to the last bit, compiled and per step.
    facl = FACLConfig(init="zero")
    actor, critic = facl.new_tables(RB)
    games = PairGames("facl", (facl.heading_sets, facl.heading_sets), C)
    kind = FIXED_INVADERS[invader]
    *_, rec = games.play(
        kind, I0, G0, (actor, critic), facl.greedy(), np.random.default_rng(0),
        frame=FRAMES["radius-aware"], record=True,
    )  # fmt: skip
    ref = CompiledGames(C).record(kind, GUARDS["optimal-r"], I0, G0)
    assert rec == ref
    guard = ACGuard(actor, critic, RB, facl.greedy(), C, np.random.default_rng(0), "radius-aware")
    assert play_game(KinematicBackend(C), FixedInvader(C, invader), guard, I0, G0) == ref


@pytest.mark.parametrize("frame", ["relative", "global"])
def test_fql_guard_compiled_equals_per_step(frame):
    f = FQLConfig().factors(0)
    q_fast, q_plain = np.zeros((225, 8)), np.zeros((225, 8))
    games = PairGames("fql", config=C)
    code = FRAMES[frame]
    *_, fast = games.play(
        FIXED_INVADERS["ne"], I0, G0, (q_fast,), f, np.random.default_rng(5),
        frame=code, record=True,
    )  # fmt: skip
    guard = FQLGuard(q_plain, RB, f, C, np.random.default_rng(5), frame)
    plain = play_game(KinematicBackend(C), FixedInvader(C, "ne"), guard, I0, G0)
    assert fast == plain
    assert np.array_equal(q_fast, q_plain) and np.count_nonzero(q_fast) > 0


def test_facl_guard_compiled_equals_per_step():
    facl = FACLConfig(init="zero", hold=100)
    f = facl.factors(0)
    a1, c1 = facl.new_tables(RB)
    a2, c2 = facl.new_tables(RB)
    games = PairGames("facl", (8, 8), C)
    *_, fast = games.play(
        FIXED_INVADERS["straight"], I0, G0, (a1, c1), f, np.random.default_rng(2), record=True
    )
    guard = ACGuard(a2, c2, RB, f, C, np.random.default_rng(2))
    plain = play_game(KinematicBackend(C), FixedInvader(C, "straight"), guard, I0, G0)
    assert fast == plain
    assert np.array_equal(a1, a2) and np.array_equal(c1, c2) and np.count_nonzero(a1) > 0


def test_aimed_circular_global_guard_compiled_equals_per_step():
    # The anywhere guard's learner: the angle input aimed at M*, the circular output, global
    # headings from a zero actor; the compiled loop and the per-step guard learn alike.
    facl = FACLConfig(init="zero", hold=100, inputs="radius-aware", defuzz="circular")
    f = facl.factors(0)
    a1, c1 = facl.new_tables(RB)
    a2, c2 = facl.new_tables(RB)
    games = PairGames("facl", (8, 8), C)
    *_, fast = games.play(
        FIXED_INVADERS["ne"], I0, G_NEAR, (a1, c1), f, np.random.default_rng(4),
        frame=FRAMES["global"], record=True,
    )  # fmt: skip
    guard = ACGuard(a2, c2, RB, f, C, np.random.default_rng(4), "global")
    plain = play_game(KinematicBackend(C), FixedInvader(C, "ne"), guard, I0, G_NEAR)
    assert fast == plain
    assert np.array_equal(a1, a2) and np.array_equal(c1, c2) and np.count_nonzero(a1) > 0
    # Its inputs are not the territory inputs': the same seed learns other tables.
    a3, c3 = FACLConfig(init="zero", hold=100, defuzz="circular").new_tables(RB)
    games.play(
        FIXED_INVADERS["ne"], I0, G_NEAR, (a3, c3), FACLConfig(init="zero", hold=100,
        defuzz="circular").factors(0), np.random.default_rng(4), frame=FRAMES["global"],
    )  # fmt: skip
    assert not np.array_equal(a1, a3)


def test_both_sides_learning_compiled_equals_per_step():
    f = FQLConfig().factors(0)
    qi1, qg1, qi2, qg2 = (np.zeros((225, 8)) for _ in range(4))
    *_, fast = PairGames("fql", config=C).play(
        LEARNING_INVADER, I0, G0, (qg1,), f, np.random.default_rng(3),
        (qi1,), f, np.random.default_rng(4), record=True,
    )  # fmt: skip
    invader = FQLInvader(qi2, RB, f, C, np.random.default_rng(4), compiled=False)
    guard = FQLGuard(qg2, RB, f, C, np.random.default_rng(3))
    plain = play_game(KinematicBackend(C), invader, guard, I0, G0)
    assert fast == plain
    assert np.array_equal(qi1, qi2) and np.array_equal(qg1, qg2)
    assert np.count_nonzero(qi1) > 0 and np.count_nonzero(qg1) > 0
    facl = FACLConfig(hold=50)
    fa = facl.factors(0)
    gi = FACLConfig(init="zero", hold=100)
    fg = gi.factors(0)
    ti1, tg1, ti2, tg2 = (
        facl.new_tables(RB),
        gi.new_tables(RB),
        facl.new_tables(RB),
        gi.new_tables(RB),
    )
    *_, fast = PairGames("facl", (8, 8), C).play(
        LEARNING_INVADER, I0, G0, tg1, fg, np.random.default_rng(3),
        ti1, fa, np.random.default_rng(4), record=True,
    )  # fmt: skip
    invader = ACInvader(*ti2, RB, fa, C, np.random.default_rng(4), compiled=False)
    guard = ACGuard(*tg2, RB, fg, C, np.random.default_rng(3))
    plain = play_game(KinematicBackend(C), invader, guard, I0, G0)
    assert fast == plain
    for x, y in zip((*ti1, *tg1), (*ti2, *tg2), strict=True):
        assert np.array_equal(x, y)


@pytest.mark.parametrize("invader_fql", [True, False], ids=["fql-invader", "facl-invader"])
def test_an_fql_table_against_an_actor_critic_compiled_equals_per_step(invader_fql):
    # Greedy, both sides: a zero FQL table breaks every tie with its generator's draws, so the
    # draw order is checked; the actor-critic side is a random actor (not the irrational one).
    from learning.kernels.guard import MixedPairGames
    from sim.core.rules import OUTCOME_NAMES

    facl = FACLConfig(init="zero", hold=7)
    actor, critic = facl.new_tables(RB)
    actor[:] = np.random.default_rng(9).uniform(-1.0, 1.0, actor.size)
    q, fq, fac = np.zeros((225, 8)), FQLConfig().greedy(), facl.greedy()
    games = MixedPairGames(facl.heading_sets, C)
    for k, (i0, g0) in enumerate([(I0, G0), (Pose(20.0, 4.0, 0.0), Pose(25.0, 25.0, 0.0))]):
        code, steps, value = games.play(
            invader_fql, i0, g0, (q, fq, np.random.default_rng(k)),
            (actor, critic, fac, np.random.default_rng(50 + k)),
        )  # fmt: skip
        fql_rng, ac_rng = np.random.default_rng(k), np.random.default_rng(50 + k)
        if invader_fql:
            invader = FQLInvader(q, RB, fq, C, fql_rng, compiled=False)
            guard = ACGuard(actor, critic, RB, fac, C, ac_rng)
        else:
            invader = ACInvader(actor, critic, RB, fac, C, ac_rng)
            guard = FQLGuard(q, RB, fq, C, fql_rng)
        plain = play_game(KinematicBackend(C), invader, guard, i0, g0)
        assert (value, steps, OUTCOME_NAMES[code]) == (plain.payoff, plain.steps, plain.outcome)
    assert np.count_nonzero(q) == 0  # greedy: nothing learned
