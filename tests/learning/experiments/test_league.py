"""The league: start sets, cross-play, its files, its refusals, and the arena stream kept apart."""

from __future__ import annotations

import csv
import io
import json

import numpy as np
import pytest

from learning.experiments.judge import league as lg
from learning.presets import preset
from learning.qtable import save_qtable
from learning.train.guard import GuardTrainingConfig, run_guard_simulations, train_response
from learning.train.run import run_training
from sim.core.starts import TrainingRegion


def _strict(text: str):
    def refuse(name):
        raise ValueError(f"not JSON: {name}")

    return json.loads(text, parse_constant=refuse)


def test_the_test_start_league_gives_the_analytic_values(run_cli, tmp_path):
    code, text, err = run_cli(["league", "--starts", "test", "--out", tmp_path / "l", "--json"])
    assert code == 0, err
    record = _strict(text)
    assert record["n_starts"] == 1
    mean = {(c["invader"], c["guard"]): c["mean"] for c in record["cells"]}
    assert len(mean) == 9  # every analytic strategy is in, listed or not
    assert round(mean[("ne", "optimal")], 3) == 3.976
    assert round(mean[("ne", "optimal-r")], 3) == 4.452
    assert 4.29 <= mean[("ne-r", "optimal-r")] <= 4.30
    for name in ("league.csv", "matrix.csv", "matrix.png"):
        assert (tmp_path / "l" / name).stat().st_size > 0
    assert (tmp_path / "l" / "matrix.png").stat().st_size > 10_000


def test_the_arena_and_contested_sets_are_fixed():
    arena = lg.start_set("arena")
    assert len(arena) == lg.ARENA_SIZE
    assert arena == lg.arena_starts()  # the same 200 starts every time
    assert len({s.pair for s in arena}) == lg.ARENA_SIZE
    contested = lg.start_set("contested")
    assert 0 < len(contested) < len(arena) and set(contested) <= set(arena)
    games = lg.LeagueGames(lg.GameConfig())
    ne, opt = lg.Entrant("ne", "invader", "ne"), lg.Entrant("optimal", "guard", "optimal")
    assert all(games.play(ne, opt, s, 0)[1] != "reached" for s in contested)
    teams = lg.start_set("arena", "2v1")
    assert len(teams) == lg.ARENA_SIZE and len(teams[0].invaders) == 2


@pytest.fixture(scope="module")
def tables(tmp_path_factory):
    """An FQL invader table and an actor-critic guard table, a few epochs each."""
    root = tmp_path_factory.mktemp("tables")
    config = preset("paper", runs=1, epochs=20, seed=5)
    sim = run_training(config).simulations[0]
    invader = root / "invader.npz"
    save_qtable(invader, config.table(sim))
    gconfig = GuardTrainingConfig(learn="guard", learner="facl", epochs=20, runs=1, seed=5)
    gsim = run_guard_simulations(gconfig)[0]
    guard = root / "guard.npz"
    save_qtable(guard, gconfig.guard_table(gsim.guard, {"config": gconfig.to_dict()}))
    return invader, guard


def test_every_league_row_replays_through_play(run_cli, tmp_path, tables):
    invader, guard = tables
    code, text, err = run_cli(
        ["league", "--invaders", f"ne,{invader}", "--guards", f"optimal,{guard}", "--starts",
         "test", "--seed", 3, "--out", tmp_path / "l", "--json"]
    )  # fmt: skip
    assert code == 0, err
    rows = list(csv.DictReader(io.StringIO((tmp_path / "l" / "league.csv").read_text())))
    assert len(rows) == 4 * 4  # three analytic and one table per side, one start
    picks = [r for r in rows if r["invader"] in ("ne", str(invader))]
    picks = [r for r in picks if r["guard"] in ("optimal-r", str(guard))]
    assert len(picks) == 4
    for n, row in enumerate(picks):
        args = ["play", "--seed", row["seed"], "--no-plot", "--out", tmp_path / f"p{n}", "--json"]
        args += ["--invader-start", f"{row['invader_x']},{row['invader_y']},{row['invader_phi']}"]
        args += ["--guard-start", f"{row['guard_x']},{row['guard_y']},{row['guard_phi']}"]
        if row["invader"] == "ne":
            args += ["--invader", "ne"]
        else:
            args += ["--invader", "fql", "--qtable", row["invader"]]
        if row["guard"] == "optimal-r":
            args += ["--guard", "optimal-r"]
        else:
            args += ["--guard", "table", "--guard-qtable", row["guard"]]
        code, text, err = run_cli(args)
        assert code == 0, err
        played = _strict(text)
        assert played["payoff"] == pytest.approx(float(row["payoff"]), abs=1e-9), row
        assert played["outcome"] == row["outcome"]


def test_a_learned_invaders_regret_is_to_the_best_analytic_one(tables):
    invader, _ = tables
    entrants = lg.parse_entrants(str(invader), "invader")
    league = lg.play_league(entrants, lg.analytic("guard"), lg.start_set("arena")[:40], "arena")
    r = lg.regret(league, "invader", str(invader), "optimal")
    best, _ = lg.best_analytic(league, "invader")
    g = league.index("guard", "optimal")
    mine = league.payoffs[league.index("invader", str(invader)), g]
    assert r["to_best_analytic"]["mean"] == pytest.approx(float(np.mean(mine - best[g])))
    # The best analytic invader is at least as good as NE from every start.
    assert r["to_best_analytic"]["mean"] >= r["to_benchmark"]["mean"]
    analytic_regret = lg.regret(league, "invader", "ne-r", "optimal")["to_best_analytic"]
    assert analytic_regret["mean"] >= 0.0 and analytic_regret["beats_every_analytic"] == 0.0


@pytest.mark.parametrize(
    "flag, value, says",
    [
        ("--invaders", "ne,zorro", "unknown policy 'zorro'"),
        ("--invaders", "ne,optimal", "'optimal' is a guard"),
        ("--invaders", "", "an empty entry"),
        ("--invaders", "ne,,straight", "an empty entry"),
        ("--invaders", "ne,ne", "listed twice"),
        ("--guards", "optimal,ne", "'ne' is an invader"),
        ("--starts", "everywhere", "invalid choice"),
        ("--games", "0", "positive integer"),
        ("--games", "201", "give 1..200"),
    ],
)
def test_bad_entrants_get_one_line_and_exit_2(run_cli, tmp_path, flag, value, says):
    code, _, err = run_cli(["league", flag, value, "--out", tmp_path / "l"])
    assert code == 2 and says in err and flag in err, err
    assert len(err.strip().splitlines()) == 1 and "Traceback" not in err
    assert not (tmp_path / "l").exists()


def test_tables_of_the_wrong_side_or_shape_are_refused(run_cli, tmp_path, tables):
    invader, guard = tables
    for args, says in (
        (["--invaders", f"ne,{guard}"], "--invaders"),
        (["--guards", f"optimal,{invader}"], "--guards"),
        (["--invaders", str(invader), "--teams", "2v1"], "trained for --teams 1v1"),
    ):
        code, _, err = run_cli(["league", *args, "--starts", "test", "--out", tmp_path / "l"])
        assert code == 2 and says in err, err
        assert len(err.strip().splitlines()) == 1 and "Traceback" not in err
    assert not (tmp_path / "l").exists()


def test_no_training_or_best_response_draws_from_the_arena_stream(monkeypatch):
    """Training, guard training and best responses, given the arena's own seed, draw elsewhere."""
    seen: list[tuple] = []
    draw = TrainingRegion.draw

    def recording(self, rng):
        seq = rng.bit_generator.seed_seq
        seen.append((seq.entropy, tuple(seq.spawn_key)))
        return draw(self, rng)

    monkeypatch.setattr(TrainingRegion, "draw", recording)
    from sim.core.starts import ARENA_REGION

    run_training(preset("paper", region=ARENA_REGION, runs=2, epochs=3, seed=lg.ARENA_SEED))
    both = GuardTrainingConfig(learn="both", epochs=3, runs=2, seed=lg.ARENA_SEED)
    sims = run_guard_simulations(both)
    seq = np.random.SeedSequence(lg.ARENA_SEED, spawn_key=(0, 1 << 22))
    train_response(both, sims[0].guard, "guard", seq, region=ARENA_REGION)
    n_training = len(seen)
    assert n_training >= 2 * 3 + 2 * 3 + 3
    lg.arena_starts(n=3)  # the arena stream itself is seen by the same recorder
    arena = [s for s in seen if s[0] == lg.ARENA_SEED and s[1][:1] == (lg.ARENA_STREAM,)]
    assert len(arena) == 3 and len(seen) == n_training + 3
    assert not any(s[1][:1] == (lg.ARENA_STREAM,) for s in seen[:n_training])


def test_a_zero_actor_critic_guard_is_judged_as_the_irrational_guard():
    # A zero actor reads heading 0 relative to the bearing to the invader: it chases, as the
    # irrational guard does, so its judged payoffs are the irrational guard's,
    # and it is never above the best analytic guard.
    from learning.experiments.judge.guards import judge_guards
    from learning.presets import guard_preset

    config = guard_preset("improved", invader="ne")
    zero = config.guard_table((np.zeros(225), np.zeros((225, config.facl.heading_sets))), {})
    judged = judge_guards([zero, zero], sets=("test", "arena"), invaders=("ne", "ne-r"))
    for name in ("test", "arena"):
        for inv in ("ne", "ne-r"):
            cell = judged[name][inv]
            assert cell["per_table"][0] == pytest.approx(cell["irrational"], abs=1e-9)
            assert cell["above"]["best_analytic"] == 0
            assert cell["best_analytic"] >= max(cell["optimal"], cell["optimal-r"])
            assert cell["regret"]["mean"] >= 0.0
    assert judged["arena"]["n_starts"] == 200 and judged["test"]["n_starts"] == 1


def test_a_physics_league_keeps_each_game_and_resumes(tmp_path, monkeypatch):
    # Each physics game is kept as it ends; a rerun with the same entrants, starts, seed and
    # physics plays none of them again and gives the same payoffs, start k with seed S + k.
    invaders, guards = (
        [lg.Entrant("ne", "invader", "ne")],
        [lg.Entrant("optimal", "guard", "optimal")],
    )
    starts = lg.start_set("arena")[:2]
    first = lg.play_league(invaders, guards, starts, "arena", seed=5, backend="physics",
                           workers=1, units=tmp_path)  # fmt: skip
    assert len(list(tmp_path.glob("*.json"))) == 2 and list(first.seeds) == [5, 6]

    def played(_task):
        raise AssertionError("a kept game was played again")

    monkeypatch.setattr(lg, "_physics_game", played)
    again = lg.play_league(invaders, guards, starts, "arena", seed=5, backend="physics",
                           workers=1, units=tmp_path)  # fmt: skip
    assert (again.payoffs == first.payoffs).all()
    # The robots are not the model: the two differ, start by start.
    model = lg.play_league(invaders, guards, starts, "arena")
    assert (np.abs(model.payoffs - first.payoffs) > 1e-6).all()


def test_a_prior_guards_payoff_map_equals_optimal_r_and_a_chaser_falls_below():
    # The radius-aware frame's zero actor is optimal-r: its row of the map is optimal-r's to the
    # bit, start by start; the relative frame's zero actor chases (the irrational guard), which
    # is well below optimal-r from some starts.
    from learning.experiments.judge.guards import guard_payoff_grids
    from learning.presets import guard_preset

    for frame in ("radius-aware", "relative"):
        config = guard_preset("improved", invader="ne", frame=frame)
        zero = config.guard_table((np.zeros(225), np.zeros((225, config.facl.heading_sets))), {})
        _, grid = guard_payoff_grids(zero, "ne", (10.0, 15.0), cells=8)
        legal = ~np.isnan(grid[0])
        assert legal.sum() > 40 and np.array_equal(np.isnan(grid[1]), ~legal)
        if frame == "radius-aware":
            assert np.array_equal(grid[0][legal], grid[1][legal])
        else:
            assert np.any(grid[0][legal] < grid[1][legal] - 0.1)


def test_games_keeps_the_first_starts_of_the_set(run_cli, tmp_path):
    code, text, err = run_cli(
        ["league", "--starts", "contested", "--games", 3, "--out", tmp_path / "l", "--json"]
    )  # fmt: skip
    assert code == 0, err
    assert json.loads(text)["n_starts"] == 3
    with (tmp_path / "l" / "league.csv").open() as f:
        rows = list(csv.DictReader(f))
    first = lg.start_set("contested")[:3]
    assert len(rows) == 3 * 3 * 3
    seen = {(float(r["invader_x"]), float(r["invader_y"])) for r in rows}
    assert seen == {(s.invaders[0].x, s.invaders[0].y) for s in first}


def test_the_robots_play_only_starts_their_chassis_fit(run_cli, tmp_path):
    # A start beside a wall would put a chassis through it: the robots' league leaves it out,
    # says so, and plays the first fitting starts (the model's league plays them all).
    from sim.physics.placement import start_fits

    contested = lg.start_set("contested")
    fitting = [s for s in contested if start_fits((*s.invaders, *s.guards))]
    assert 0 < len(fitting) < len(contested)
    code, text, err = run_cli(
        ["league", "--starts", "contested", "--backend", "physics", "--games", 1,
         "--invaders", "ne", "--workers", 1, "--out", tmp_path / "l", "--json"]
    )  # fmt: skip
    assert code == 0, err
    record = json.loads(text)
    assert record["starts_through_a_wall"] == len(contested) - len(fitting)
    assert f"the robots play the other {len(fitting)}" in err
    with (tmp_path / "l" / "league.csv").open() as f:
        rows = list(csv.DictReader(f))
    assert {(float(r["invader_x"]), float(r["guard_x"])) for r in rows} == {
        (fitting[0].invaders[0].x, fitting[0].guards[0].x)
    }


def test_robot_starts_keep_the_fitting_starts_in_order():
    from sim.physics.placement import start_fits

    arena = lg.start_set("arena")
    kept = lg.robot_starts(arena)
    assert kept == [s for s in arena if start_fits((*s.invaders, *s.guards))]
    assert 0 < len(kept) < len(arena)
