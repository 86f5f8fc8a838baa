"""The team learning game: the compiled loops, the per-step form and 1v1 as today's learner."""

from __future__ import annotations

import numpy as np
import pytest

from learning.facl import FACLConfig
from learning.fql import FQLConfig
from learning.fuzzy import default_rule_base
from learning.kernels import team as team_kernel
from learning.kernels.pair import CompiledACGames, CompiledGames
from learning.kernels.team import CompiledTeamLearning, TeamACL, TeamFQL, play_team_learning_game
from sim.core.config import GameConfig
from sim.core.policies import GUARD_IRRATIONAL, GUARD_OPTIMAL, INVADER_FQL, Pose
from sim.team.backend import KinematicTeamBackend
from sim.team.game import TeamGuards

RB = default_rule_base()
INV = np.array([[7.0, 8.0, 0.0], [9.5, 6.0, 0.3], [12.0, 5.0, 0.0]])
GRD = np.array([[4.0, 24.0, 0.0], [9.0, 26.0, 1.0]])


@pytest.mark.parametrize("guard", [GUARD_OPTIMAL, GUARD_IRRATIONAL])
def test_1v1_team_fql_game_is_the_1v1_learners_game(guard):
    cfg = FQLConfig()
    team = CompiledTeamLearning(RB)
    for j in (0, 5):
        q1, q2 = np.zeros((RB.n_rules, RB.n_actions)), np.zeros((RB.n_rules, RB.n_actions))
        r1, r2 = np.random.default_rng(j), np.random.default_rng(j)
        _, steps, value = CompiledGames().play(
            INVADER_FQL, guard, Pose(7, 8, 0), Pose(4, 24, 0), q1, cfg.factors(j), r1
        )
        rec = team.play(guard, INV[:1], GRD[:1], (q2,), cfg.factors(j), r2)
        assert (rec.steps, rec.payoffs[0]) == (steps, value)
        assert np.array_equal(q1, q2) and np.any(q1 != 0.0)
        assert r1.random() == r2.random()  # the same draws were taken


def test_1v1_team_facl_game_is_the_1v1_learners_game():
    cfg = FACLConfig(hold=7)
    team = CompiledTeamLearning(RB, cfg.heading_sets)
    a1, c1 = cfg.new_tables(RB)
    a2, c2 = a1.copy(), c1.copy()
    r1, r2 = np.random.default_rng(3), np.random.default_rng(3)
    one = CompiledACGames(cfg.heading_sets)
    for j in range(2):
        *_, rec1 = one.play(
            GUARD_OPTIMAL, Pose(7, 8, 0), Pose(4, 24, 0), a1, c1, cfg.factors(j), r1, record=True
        )
        rec = team.play(GUARD_OPTIMAL, INV[:1], GRD[:1], (a2, c2), cfg.factors(j), r2, True)
        assert np.array_equal(rec.trajectory, rec1.trajectory, equal_nan=True)
    assert np.array_equal(a1, a2) and np.array_equal(c1, c2) and np.any(c1 != 0.0)


def _per_step(learners, guards: str):
    game = GameConfig()
    return play_team_learning_game(
        KinematicTeamBackend(game), learners, TeamGuards(game, guards), INV, GRD
    )


@pytest.mark.parametrize("guard", ["optimal", "irrational"])
def test_3v2_fql_per_step_form_is_the_compiled_loop(guard, monkeypatch):
    game = GameConfig()
    calls = []
    real = team_kernel.fql_learn

    def counted(*args):
        calls.append(args[-2])  # done
        return real(*args)

    f = FQLConfig().factors(0)
    q1, q2 = np.zeros((RB.n_rules, RB.n_actions)), np.zeros((RB.n_rules, RB.n_actions))
    code = GUARD_OPTIMAL if guard == "optimal" else GUARD_IRRATIONAL
    compiled = CompiledTeamLearning(RB).play(
        code, INV, GRD, (q1,), f, np.random.default_rng(1), True
    )
    # The plain form looks fql_learn up at each call: count the updates it makes. (Patched
    # only now: a build compiled while it is patched would find a Python function there.)
    monkeypatch.setattr(team_kernel, "fql_learn", counted)
    plain = _per_step(TeamFQL(q2, RB, f, game, np.random.default_rng(1), compiled=False), guard)
    assert plain.outcomes == compiled.outcomes and plain.payoffs == compiled.payoffs
    assert plain.invader_steps == compiled.invader_steps
    assert np.array_equal(plain.trajectory, compiled.trajectory, equal_nan=True)
    assert np.array_equal(q1, q2) and np.any(q1 != 0.0)
    # One update per invader per step it played, its last one ending its game: a finished
    # invader stops learning.
    assert len(calls) == sum(plain.invader_steps) and sum(calls) == 3


def test_3v2_facl_per_step_form_is_the_compiled_loop():
    game = GameConfig()
    cfg = FACLConfig(hold=9)
    f = cfg.factors(0)
    a1, c1 = cfg.new_tables(RB)
    a2, c2 = a1.copy(), c1.copy()
    compiled = CompiledTeamLearning(RB, cfg.heading_sets).play(
        GUARD_OPTIMAL, INV, GRD, (a1, c1), f, np.random.default_rng(2), True
    )
    learners = TeamACL(a2, c2, RB, f, game, np.random.default_rng(2), compiled=False)
    plain = _per_step(learners, "optimal")
    assert plain.outcomes == compiled.outcomes and plain.payoffs == compiled.payoffs
    assert np.array_equal(plain.trajectory, compiled.trajectory, equal_nan=True)
    assert np.array_equal(a1, a2) and np.array_equal(c1, c2) and np.any(c1 != 0.0)
