"""The radius-aware team pair ``optimal-r`` / ``ne-r``: 1v1 is the two-player game bit for bit,
and every loop that plays it (per-step, compiled, through a team backend, with learning
invaders) gives the same bits (docs/rules.md §6)."""

import numpy as np
import pytest

from learning.fql import FQLConfig
from learning.fuzzy import default_rule_base
from learning.kernels.team import CompiledTeamLearning, TeamFQL, play_team_learning_game
from learning.train.team import team_benchmark
from sim.core.backend import KinematicBackend
from sim.core.config import GameConfig
from sim.core.game import play_game
from sim.core.policies import FixedInvader, Guard
from sim.core.rules import CAPTURED, RUNNING
from sim.team.backend import KinematicTeamBackend
from sim.team.game import (
    CompiledTeamGames,
    TeamGuards,
    TeamInvaders,
    play_team_game,
    team_commands_compiled,
)
from sim.team.rules import (
    TEAM_GUARDS,
    TEAM_INVADERS,
    TeamConfig,
    draw_team_starts,
    new_team_workspace,
    steer_team,
)
from sim.util.validate import ConfigError

C = GameConfig()
GAMES = CompiledTeamGames(C)
RADIUS_PAIRS = [("ne-r", "optimal-r"), ("ne", "optimal-r"), ("ne-r", "optimal")]
"""Every pairing with a radius-aware side among the paper's (ne, optimal)."""
PAIRS = [*RADIUS_PAIRS, ("straight", "optimal-r"), ("ne-r", "irrational")]
"""Those and the radius-aware sides against the simple strategies."""


def _random_team(seed, n, m, game=C):
    rng = np.random.default_rng(seed)
    inv, grd = draw_team_starts(rng, n, m, game)
    inv = [(x, y, rng.uniform(-np.pi, np.pi)) for x, y, _ in inv]
    grd = [(x, y, rng.uniform(-np.pi, np.pi)) for x, y, _ in grd]
    return TeamConfig(f"{n}v{m}", inv, grd, game)


def _two_player(invaders, guards, team):
    return play_game(
        KinematicBackend(C), FixedInvader(C, invaders), Guard(C, guards),
        team.invader_starts[0], team.guard_starts[0],
    )  # fmt: skip


def _same(a, b):
    assert a.outcomes == b.outcomes and a.payoffs == b.payoffs and a.steps == b.steps
    assert a.invader_steps == b.invader_steps
    assert np.array_equal(a.trajectory, b.trajectory, equal_nan=True)


@pytest.mark.parametrize(("invaders", "guards"), RADIUS_PAIRS)
def test_1v1_from_the_paper_start_is_the_two_player_radius_aware_game(invaders, guards):
    ref = _two_player(invaders, guards, TeamConfig("1v1"))
    team = TeamConfig("1v1")
    for rec in (play_team_game(team, invaders, guards), GAMES.play(team, invaders, guards, True)):
        assert rec.game_record() == ref  # trajectory, outcome, payoff, steps: every bit
        assert rec.team_payoff == ref.payoff and rec.steps == ref.steps
    # The two-player game's figures from this start (docs/rules.md §2).
    expected = {
        ("ne-r", "optimal-r"): 4.294,
        ("ne", "optimal-r"): 4.452,
        ("ne-r", "optimal"): 3.960,
    }
    assert round(ref.payoff, 3) == expected[invaders, guards]


@pytest.mark.parametrize(("invaders", "guards"), PAIRS)
def test_1v1_from_random_starts_is_the_two_player_radius_aware_game(invaders, guards):
    for seed in range(4):
        team = _random_team(seed, 1, 1)
        ref = _two_player(invaders, guards, team)
        assert GAMES.play(team, invaders, guards, record=True).game_record() == ref
        got = play_team_game(team, invaders, guards, backend=KinematicTeamBackend(C))
        assert got.game_record() == ref


@pytest.mark.parametrize("shape", [(2, 1), (1, 2), (2, 2), (3, 2), (2, 3), (3, 3)])
def test_compiled_commands_equal_the_per_step_players_radius_aware(shape):
    """State by state (some invaders finished): the compiled team step's headings and
    commands are the per-step players' (plain Python) to the bit."""
    n, m = shape
    p = C.kernel()
    values = np.array(p, dtype=np.float64)
    rng = np.random.default_rng(40 + 10 * n + m)
    for invaders, guards in PAIRS:
        team = _random_team(int(rng.integers(1 << 30)), n, m)
        inv, grd = team.start_arrays()
        status = np.where(rng.random(n) < 0.3, CAPTURED, RUNNING).astype(np.int64)
        status[int(rng.integers(n))] = RUNNING
        head_i, head_g = np.zeros(n), np.zeros(m)
        TeamInvaders(C, invaders).headings(inv, status, grd, head_i)
        TeamGuards(C, guards).headings(inv, status, grd, head_g)
        w_i, w_g = np.zeros(n), np.zeros(m)
        steer_team(inv, status, grd, head_i, head_g, p, w_i, w_g)
        ws = new_team_workspace()
        heads = np.zeros((4, 8))
        team_commands_compiled(
            TEAM_INVADERS[invaders], TEAM_GUARDS[guards], inv, status, grd, values,
            ws.pairs, ws.values, ws.column_invader, ws.target, *ws.assign, heads,
        )  # fmt: skip
        live = status == RUNNING
        assert np.array_equal(heads[0, :n][live], head_i[live])
        assert np.array_equal(heads[1, :m], head_g)
        assert np.array_equal(heads[2, :n], w_i, equal_nan=True)
        assert np.array_equal(heads[3, :m], w_g)


@pytest.mark.parametrize(
    ("shape", "pair"), list(zip([(2, 1), (1, 2), (2, 2), (3, 2), (2, 3)], PAIRS, strict=True))
)
def test_compiled_loop_equals_the_per_step_runner_radius_aware(shape, pair):
    n, m = shape
    short = GameConfig(time_limit=1.0)  # the plain M* search is slow: 100 steps
    team = _random_team(900 + 10 * n + m, n, m, short)
    plain = play_team_game(team, *pair)
    _same(CompiledTeamGames(short).play(team, *pair, record=True), plain)


@pytest.mark.parametrize("shape", [(2, 1), (1, 2), (2, 2), (3, 2), (2, 3), (3, 3)])
def test_the_team_backend_path_equals_the_compiled_loop_radius_aware(shape):
    """Whole games: the robots' loop (compiled commands and rules) on the ideal model, the
    compiled whole-game loop and its hot path agree to the bit."""
    n, m = shape
    outcomes = set()
    for k, (invaders, guards) in enumerate(PAIRS):
        team = _random_team(600 + 10 * n + m + k, n, m)
        fast = GAMES.play(team, invaders, guards, record=True)
        _same(play_team_game(team, invaders, guards, KinematicTeamBackend(C)), fast)
        inv, grd = team.start_arrays()
        kinds = (TEAM_INVADERS[invaders], TEAM_GUARDS[guards])
        assert GAMES.play_arrays(*kinds, inv, grd) == (fast.team_payoff, fast.reached, fast.steps)
        outcomes.update(fast.outcomes)
    assert "captured" in outcomes


def test_the_radius_aware_guards_play_another_game():
    # From the default starts each radius-aware side changes the game (it is not P* renamed),
    # and its own pairing differs from the paper's.
    for shape in ("2v1", "2v2", "3v2"):
        team = TeamConfig(shape)
        values = {pair: GAMES.play(team, *pair).team_payoff for pair in
                  [("ne", "optimal"), *RADIUS_PAIRS]}  # fmt: skip
        assert len(set(values.values())) == 4, values


def test_fql_invaders_against_the_radius_aware_guard_team():
    rb = default_rule_base()
    f = FQLConfig().factors(0)
    inv = np.array([[7.0, 8.0, 0.0], [9.5, 6.0, 0.3]])
    grd = np.array([[4.0, 24.0, 0.0], [9.0, 26.0, 1.0]])
    short = GameConfig(time_limit=5.0)
    q1, q2, q3 = (np.zeros((rb.n_rules, rb.n_actions)) for _ in range(3))
    compiled = CompiledTeamLearning(rb, config=short).play(
        TEAM_GUARDS["optimal-r"], inv, grd, (q1,), f, np.random.default_rng(4), True
    )
    learners = TeamFQL(q2, rb, f, short, np.random.default_rng(4))
    plain = play_team_learning_game(
        KinematicTeamBackend(short), learners, TeamGuards(short, "optimal-r"), inv, grd
    )
    _same(plain, compiled)
    assert np.array_equal(q1, q2) and np.any(q1 != 0.0)
    # The guards' own M* tables do not leak into the learners' inputs: against the paper's
    # guards the learners start from the same state and the game differs.
    other = CompiledTeamLearning(rb, config=short).play(
        TEAM_GUARDS["optimal"], inv, grd, (q3,), f, np.random.default_rng(4), True
    )
    assert not np.array_equal(other.trajectory, compiled.trajectory, equal_nan=True)
    assert np.array_equal(other.trajectory[0], compiled.trajectory[0], equal_nan=True)


def test_the_team_benchmark_plays_the_radius_aware_guards():
    for shape in ("2v1", "3v3"):
        ne = team_benchmark(shape, "optimal-r")
        assert ne.team_payoff == GAMES.play(TeamConfig(shape), "ne", "optimal-r").team_payoff
        assert ne.team_payoff != team_benchmark(shape, "optimal").team_payoff


def test_unknown_team_strategies_are_one_line_errors_naming_the_radius_aware_ones():
    with pytest.raises(ConfigError) as err:
        GAMES.play(TeamConfig("2v2"), "fql")
    assert str(err.value) == (
        "invaders: must be one of ne, straight, got 'fql'; also allowed: ne-r (radius-aware)"
    )
    with pytest.raises(ConfigError) as err:
        play_team_game(TeamConfig("2v2"), "ne", "table")
    assert str(err.value) == (
        "guards: must be one of optimal, irrational, got 'table'; also allowed: optimal-r "
        "(radius-aware)"
    )
