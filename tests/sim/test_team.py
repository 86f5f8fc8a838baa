"""The team game's configuration, starts and rules (docs/rules.md §6)."""

import numpy as np
import pytest

from sim.core.config import GameConfig
from sim.core.rules import CAPTURED, REACHED, RUNNING, TIMEOUT
from sim.team.rules import (
    DEFAULT_GUARD_STARTS,
    DEFAULT_INVADER_STARTS,
    TeamConfig,
    assign_guards,
    constraining_guard,
    draw_team_starts,
    invader_outcome,
    new_team_workspace,
    pair_tables,
    parse_teams,
    team_payoff,
    update_outcomes,
)
from sim.util.validate import ConfigError

C = GameConfig()
P = C.kernel()


@pytest.mark.parametrize("teams", ["0v2", "9v1", "2x2", "1v9", "v2", "2v", "", "1v1 "])
def test_bad_teams_name_the_field_and_the_range(teams):
    with pytest.raises(ConfigError) as err:
        parse_teams(teams)
    assert str(err.value) == f"teams: must be NvM with 1 <= N, M <= 8, got {teams!r}"


def test_team_shapes_parse():
    assert parse_teams("1v1") == (1, 1)
    assert parse_teams("3v2") == (3, 2)
    assert parse_teams("8v8") == (8, 8)
    with pytest.raises(ConfigError, match="teams: must be NvM"):
        parse_teams(22)


def test_default_starts_are_documented_and_legal():
    team = TeamConfig("8v8")
    assert [p[:2] for p in team.invader_starts] == list(DEFAULT_INVADER_STARTS)
    assert [p[:2] for p in team.guard_starts] == list(DEFAULT_GUARD_STARTS)
    assert team.invader_starts[0] == (5.0, 5.0, 0.0) and team.guard_starts[0] == (5.0, 25.0, 0.0)
    assert all(p.phi == 0.0 for p in team.invader_starts + team.guard_starts)
    small = TeamConfig("2v3")
    assert (small.n_invaders, small.n_guards) == (2, 3)
    assert small.invader_starts == team.invader_starts[:2]


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        (
            {"teams": "2v1", "invader_starts": [(5, 5)]},
            "invader_starts: needs 2 starts (one per invader), got 1",
        ),
        (
            {"teams": "1v2", "guard_starts": [(5, 25), (9, 25), (1, 1)]},
            "guard_starts: needs 2 starts (one per guard), got 3",
        ),
        (
            {"teams": "2v2", "invader_starts": [(5, 5), (10.5, 25)]},
            "invader_starts[1]: starts 0.5 from guard_starts[1], within the capture distance; "
            "allowed distance > 2",
        ),
        (
            {"teams": "1v2", "guard_starts": [(5, 25), (31, 3)]},
            "guard_starts[1]: (31, 3) is outside the arena; allowed 0 <= x, y <= 30",
        ),
        (
            {"teams": "2v1", "invader_starts": [(5, 5), (20, 16)]},
            "invader_starts[1]: (20, 16) is inside the territory; the distance to (20, 15) "
            "must exceed 2",
        ),
        ({"teams": "2v1", "invader_starts": 7}, "invader_starts: must be a list"),
        ({"teams": "1v1", "invader_starts": [(1, "a")]}, "invader_starts[0]: must be"),
    ],
)
def test_bad_starts_give_one_line_errors(kwargs, message):
    with pytest.raises(ConfigError) as err:
        TeamConfig(**kwargs)
    assert str(err.value).startswith(message)
    assert "\n" not in str(err.value)


def test_team_mates_may_stand_anywhere_relative_to_each_other():
    team = TeamConfig("2v2", [(5, 5), (5, 5, 1.0)], [(20, 15), (20, 15.5)])
    assert team.invader_starts[1] == (5.0, 5.0, 1.0)


@pytest.mark.parametrize(("n", "m"), [(1, 1), (3, 2), (8, 8)])
def test_random_starts_are_legal_and_repeat_with_the_seed(n, m):
    for seed in range(20):
        inv, grd = draw_team_starts(np.random.default_rng(seed), n, m, C)
        TeamConfig(f"{n}v{m}", inv, grd)  # raises if illegal
        assert draw_team_starts(np.random.default_rng(seed), n, m, C) == (inv, grd)
    assert draw_team_starts(np.random.default_rng(1), n, m) != draw_team_starts(
        np.random.default_rng(2), n, m
    )


def _arrays(inv, grd):
    return np.array(inv, dtype=float), np.array(grd, dtype=float)


def test_pairwise_value_is_zero_when_the_invader_reaches_first():
    inv, grd = _arrays([(17.0, 15.0, 0.0), (5.0, 5.0, 0.0)], [(5.0, 25.0, 0.0)])
    ws = new_team_workspace()
    status = np.zeros(2, dtype=np.int64)
    pair_tables(inv, status, grd, P, ws)
    assert ws.pairs[0, 0, 0] == 0.0
    assert (ws.pairs[2, 0, 0], ws.pairs[3, 0, 0]) == (20.0, 15.0)
    # The paper's pair by hand: C = (k^2 A - B) / (k^2 - 1), R = k |A - B| / (k^2 - 1).
    k2 = (C.guard_speed / C.invader_speed) ** 2
    centre = (k2 * np.array([5.0, 5.0]) - np.array([5.0, 25.0])) / (k2 - 1.0)
    radius = np.sqrt(k2) * 20.0 / (k2 - 1.0)
    by_hand = np.linalg.norm(np.array([20.0, 15.0]) - centre) - radius
    assert ws.pairs[0, 0, 1] == pytest.approx(by_hand, rel=1e-12)
    assert ws.pairs[0, 0, 1] == pytest.approx(2.902, abs=1e-3)
    assert ws.pairs[1, 0, 1] == pytest.approx(20.0)


def test_most_constraining_guard_ties_go_to_the_nearest_then_the_lowest_index():
    ws = new_team_workspace()
    ws.pairs[0, :3, 0] = [0.0, 0.0, 0.0]
    ws.pairs[1, :3, 0] = [9.0, 4.0, 4.0]
    assert constraining_guard(0, 3, ws) == 1
    ws.pairs[0, 2, 0] = 1.0
    assert constraining_guard(0, 3, ws) == 2


def test_assignment_covers_every_invader_and_ties_go_to_the_nearest_guards():
    # 1v3: the invader reaches first against all three guards (V = 0); c = 3 columns of it.
    inv, grd = _arrays([(17.0, 15.0, 0.0)], [(5.0, 25.0, 0.0), (25.0, 5.0, 0.0), (0.5, 0.5, 0)])
    ws = new_team_workspace()
    status = np.zeros(1, dtype=np.int64)
    pair_tables(inv, status, grd, P, ws)
    assign_guards(1, status, 3, ws)
    assert list(ws.target[:3]) == [0, 0, 0]
    # 3v2 with a finished invader: the two guards share the two still playing.
    inv, grd = _arrays([(5, 5, 0), (25, 28, 0), (5, 28, 0)], [(5, 25, 0), (25, 25, 0)])
    status = np.array([RUNNING, CAPTURED, RUNNING])
    pair_tables(inv, status, grd, P, ws)
    assign_guards(3, status, 2, ws)
    assert sorted(ws.target[:2]) == [0, 2]
    assert ws.target[0] == 2  # the guard at (5, 25) is 3 from I_2


def test_termination_per_invader_capture_before_reaching_and_timeout():
    grd = np.array([[20.0, 13.5, 0.0]])
    inv = np.array([[20.0, 15.0, 0.0], [19.0, 15.0, 0.0], [5.0, 5.0, 0.0]])
    assert invader_outcome(0, inv, grd, 1, 1, P) == CAPTURED  # both hold: capture wins
    inv[0] = (20.0, 16.9, 0.0)
    assert invader_outcome(0, inv, grd, 1, 1, P) == REACHED
    status = np.array([RUNNING, RUNNING, RUNNING])
    finished = np.zeros(3, dtype=np.int64)
    assert update_outcomes(inv, status, finished, grd, 7, P) == 1
    assert list(status) == [REACHED, CAPTURED, RUNNING] and list(finished) == [7, 7, 0]
    assert update_outcomes(inv, status, finished, grd, P.max_steps, P) == 0
    assert status[2] == TIMEOUT and finished[2] == P.max_steps


def test_a_body_contact_is_a_capture_and_only_for_invaders_still_playing():
    grd = np.array([[5.0, 25.0, 0.0]])
    inv = np.array([[20.0, 16.9, 0.0], [10.0, 10.0, 0.0], [12.0, 8.0, 0.0], [5.0, 5.0, 0.0]])
    status = np.array([RUNNING, RUNNING, CAPTURED, RUNNING])
    finished = np.array([0, 0, 3, 0])
    touch = np.array([True, True, True, False])  # far from the guard, yet touching it
    assert update_outcomes(inv, status, finished, grd, 9, P, touch) == 1
    # A touch beats reaching (capture first); a finished invader keeps its outcome and step.
    assert list(status) == [CAPTURED, CAPTURED, CAPTURED, RUNNING]
    assert list(finished) == [9, 9, 3, 0]
    status[:] = RUNNING
    no_touch = np.zeros(4, dtype=bool)
    assert update_outcomes(inv, status, finished, grd, 9, P, no_touch) == 3
    assert status[0] == REACHED


def test_team_payoff_is_the_mean_distance():
    inv = np.array([[20.0, 18.0, 0.0], [24.0, 15.0, 0.0]])
    assert team_payoff(inv, 2, P) == 3.5


def test_assignment_shortcuts_match_the_solver():
    from sim.team.assignment import new_assignment_workspace, solve_assignment

    rng = np.random.default_rng(3)
    solver_ws = new_assignment_workspace(16)
    shapes = [(1, 1), (1, 4), (3, 1), (5, 1), (2, 2), (3, 5), (8, 8)]
    for _ in range(40):
        for n, m in shapes:
            ws = new_team_workspace()
            ws.pairs[0, :m, :n] = np.where(rng.random((m, n)) < 0.4, 0.0, rng.uniform(1, 9, (m, n)))
            ws.pairs[0, :m, :n] = np.round(ws.pairs[0, :m, :n], 1)  # exact ties too
            ws.pairs[1, :m, :n] = rng.uniform(2.0, 40.0, (m, n))
            status = np.where(rng.random(n) < 0.3, CAPTURED, RUNNING).astype(np.int64)
            if not (status == RUNNING).any():
                status[rng.integers(n)] = RUNNING
            assign_guards(n, status, m, ws)
            live = np.flatnonzero(status == RUNNING)
            columns = np.repeat(live, -(-m // len(live)))
            w = np.zeros((8, 16))
            w[:m, : len(columns)] = ws.pairs[0, :m][:, columns] - 1e-6 * ws.pairs[1, :m][:, columns]
            assert solve_assignment(w, m, len(columns), solver_ws)
            assert list(ws.target[:m]) == list(columns[solver_ws.ints[5, :m]])
