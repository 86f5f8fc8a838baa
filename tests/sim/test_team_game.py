"""Team games: the compiled loop equals the per-step runner; 1v1 is today's game bit for bit."""

import numpy as np
import pytest

from sim.core.backend import KinematicBackend
from sim.core.config import GameConfig
from sim.core.game import play_game
from sim.core.policies import FixedInvader, Guard, Pose
from sim.core.record import TRAJECTORY_COLUMNS
from sim.team.backend import KinematicTeamBackend
from sim.team.game import CompiledTeamGames, play_team_game, trajectory_columns
from sim.team.rules import TeamConfig, draw_team_starts
from sim.util.validate import ConfigError

C = GameConfig()
GAMES = CompiledTeamGames(C)


def _random_team(seed, n, m):
    rng = np.random.default_rng(seed)
    inv, grd = draw_team_starts(rng, n, m, C)
    # Random headings too: the start rules leave them free.
    inv = [(x, y, rng.uniform(-np.pi, np.pi)) for x, y, _ in inv]
    grd = [(x, y, rng.uniform(-np.pi, np.pi)) for x, y, _ in grd]
    return TeamConfig(f"{n}v{m}", inv, grd)


@pytest.mark.parametrize("guards", ["optimal", "irrational"])
@pytest.mark.parametrize("invaders", ["ne", "straight"])
def test_1v1_from_the_paper_start_is_todays_game(invaders, guards):
    ref = play_game(
        KinematicBackend(C), FixedInvader(C, invaders), Guard(C, guards),
        Pose(5.0, 5.0, 0.0), Pose(5.0, 25.0, 0.0),
    )  # fmt: skip
    team = TeamConfig("1v1")
    plain = play_team_game(team, invaders, guards)
    fast = GAMES.play(team, invaders, guards, record=True)
    for rec in (plain, fast):
        assert rec.game_record() == ref  # trajectory, outcome, payoff, steps: every bit
        assert rec.team_payoff == ref.payoff and rec.steps == rec.invader_steps[0] == ref.steps
        assert rec.reached == (ref.outcome == "reached")
    if (invaders, guards) == ("ne", "optimal"):
        assert round(ref.payoff, 3) == 3.976


@pytest.mark.parametrize("guards", ["optimal", "irrational"])
def test_1v1_from_random_starts_is_todays_game(guards):
    for seed in range(6):
        team = _random_team(seed, 1, 1)
        ref = play_game(
            KinematicBackend(C), FixedInvader(C, "ne"), Guard(C, guards),
            team.invader_starts[0], team.guard_starts[0],
        )  # fmt: skip
        assert play_team_game(team, "ne", guards).game_record() == ref
        assert GAMES.play(team, "ne", guards, record=True).game_record() == ref


@pytest.mark.parametrize("shape", [(2, 1), (1, 2), (2, 2), (3, 2), (2, 3), (4, 3), (3, 8)])
def test_compiled_loop_equals_the_per_step_runner(shape):
    n, m = shape
    outcomes = set()
    for seed in range(3):
        team = _random_team(100 * n + 10 * m + seed, n, m)
        for invaders, guards in (
            ("ne", "optimal"),
            ("straight", "irrational"),
            ("ne", "irrational"),
        ):
            plain = play_team_game(team, invaders, guards)
            fast = GAMES.play(team, invaders, guards, record=True)
            assert fast.outcomes == plain.outcomes and fast.payoffs == plain.payoffs
            assert fast.invader_steps == plain.invader_steps and fast.steps == plain.steps
            assert fast.team_payoff == plain.team_payoff and fast.reached == plain.reached
            assert np.array_equal(fast.trajectory, plain.trajectory, equal_nan=True)
            # The hot path gives the same team figures.
            inv, grd = team.start_arrays()
            kinds = ({"ne": 0, "straight": 1}[invaders], {"optimal": 0, "irrational": 1}[guards])
            value, reached, steps = GAMES.play_arrays(*kinds, inv, grd)
            assert (value, reached, steps) == (plain.team_payoff, plain.reached, plain.steps)
            outcomes.update(plain.outcomes)
    assert "captured" in outcomes


def test_a_finished_invader_stops_and_records_no_command():
    rec = play_team_game(TeamConfig("2v1"), "ne", "optimal")
    assert rec.outcomes == ("captured", "reached")
    first = min(rec.invader_steps)
    k = rec.invader_steps.index(first)
    traj = rec.trajectory
    assert rec.steps == max(rec.invader_steps) > first
    assert np.all(traj[first:, 3 * k : 3 * k + 3] == traj[first, 3 * k : 3 * k + 3])
    assert np.all(np.isnan(traj[first:, 3 * 3 + k])) and not np.isnan(traj[first - 1, 9 + k])
    assert rec.payoffs[k] == pytest.approx(np.hypot(traj[-1, 3 * k] - 20, traj[-1, 3 * k + 1] - 15))
    assert rec.team_payoff == (rec.payoffs[0] + rec.payoffs[1]) / 2 and rec.reached == 1


def test_time_limit_ends_every_invader_still_playing_as_timeout():
    short = GameConfig(time_limit=2.0)
    team = TeamConfig("3v2", game=short)
    for rec in (play_team_game(team), CompiledTeamGames(short).play(team)):
        assert rec.outcomes == ("timeout",) * 3 and rec.invader_steps == (200,) * 3
        assert rec.steps == 200 and rec.reached == 0


def test_record_summary_and_columns():
    rec = GAMES.play(TeamConfig("2v3"), record=True)
    s = rec.summary()
    assert s["payoff"] == rec.team_payoff and s["reached"] == rec.reached
    assert [i["outcome"] for i in s["invaders"]] == list(rec.outcomes)
    assert rec.trajectory.shape == (rec.steps + 1, len(trajectory_columns(2, 3))) == (
        rec.steps + 1, 20,
    )  # fmt: skip
    assert trajectory_columns(1, 1) == TRAJECTORY_COLUMNS
    assert trajectory_columns(2, 3)[3] == "invader1_x" and trajectory_columns(2, 3)[-1] == (
        "guard2_omega"
    )
    with pytest.raises(ValueError, match="only a recorded 1v1"):
        rec.game_record()
    assert GAMES.play(TeamConfig("2v3")).trajectory is None


def test_unknown_strategies_are_refused():
    with pytest.raises(ConfigError, match="guards: must be one of optimal, irrational"):
        play_team_game(TeamConfig("1v1"), "ne", "lazy")
    with pytest.raises(ConfigError, match="invaders: must be one of ne, straight, got 'fql'"):
        GAMES.play(TeamConfig("1v1"), "fql")


def test_csv_and_figure_of_a_team_game(tmp_path):
    from sim.plotting import plot_team_game

    rec = play_team_game(TeamConfig("3v2"))
    rec.to_csv(str(tmp_path / "game.csv"))
    lines = (tmp_path / "game.csv").read_text().splitlines()
    assert lines[0].split(",")[:5] == ["step", "t_s", "invader0_x", "invader0_y", "invader0_phi"]
    assert len(lines) == rec.steps + 2 and lines[1].startswith("0,0.00,5,5,0,9,5,0")
    plot_team_game(rec, C, tmp_path / "team.png", title="3v2")
    assert (tmp_path / "team.png").stat().st_size > 10_000
    bare = GAMES.play(TeamConfig("3v2"))
    with pytest.raises(ValueError, match="without a trajectory"):
        plot_team_game(bare, C, tmp_path / "x.png")
    with pytest.raises(ValueError, match="without a trajectory"):
        bare.to_csv(str(tmp_path / "x.csv"))


@pytest.mark.parametrize("shape", [(1, 1), (2, 2), (3, 2)])
def test_the_kinematic_team_backend_gives_the_same_bits(shape):
    """The backend-driven runner on the ideal model is the built-in per-step game, to the bit."""
    n, m = shape
    for seed in range(3):
        team = _random_team(100 + seed, n, m)
        for guards in ("optimal", "irrational"):
            ref = play_team_game(team, "ne", guards)
            got = play_team_game(team, "ne", guards, backend=KinematicTeamBackend(C))
            assert got.outcomes == ref.outcomes and got.payoffs == ref.payoffs
            np.testing.assert_array_equal(got.trajectory, ref.trajectory)


def test_a_finished_invader_is_held_by_the_backend():
    backend = KinematicTeamBackend(C)
    backend.reset(np.array([[5.0, 5.0, 0.0], [9.0, 5.0, 0.0]]), np.array([[5.0, 25.0, 0.0]]))
    obs = backend.step(np.zeros(2), np.zeros(1), np.array([True, False]))
    assert obs.invaders[1].tolist() == [9.0, 5.0, 0.0] and obs.invaders[0, 0] > 5.0
    assert not obs.contact.any()
