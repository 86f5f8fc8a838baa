"""Guard training runs, arena starts and regret, best responses, and their commands."""

import csv
import json
import math

import numpy as np
import pytest

from learning.experiments.judge import league as lg
from learning.experiments.judge.exploitability import pair_tables, run_exploitability
from learning.experiments.judge.regret import arena_starts, regret_from_arena
from learning.fuzzy import default_rule_base
from learning.kernels.guard import LEARNING_INVADER
from learning.presets import guard_preset, preset
from learning.qtable import load_qtable
from learning.train.guard import (
    GuardSimulation,
    GuardTrainingConfig,
    run_guard_simulations,
    train_response,
)
from sim.core.config import GameConfig
from sim.core.policies import Pose
from sim.core.rules import check_starts

C = GameConfig()


def test_arena_starts_obey_the_start_rules_and_spread_over_the_arena():
    starts = arena_starts(7, 300)
    for i, g in starts:
        check_starts(C, i, g)  # raises on an illegal pair
    xs = np.array([[i.x, i.y, g.x, g.y] for i, g in starts])
    assert xs.min() < 2.0 and xs.max() > 28.0
    # Some guards start on or inside the territory: it is allowed.
    assert any(math.hypot(g.x - 20, g.y - 15) < 5 for _, g in starts)
    assert arena_starts(7, 5) == starts[:5] and arena_starts(8, 5) != starts[:5]


def test_the_ne_invader_has_zero_regret():
    r = regret_from_arena("ne", "optimal", 30, seed=3)["regret"]
    assert r["n"] == 30
    assert r["mean"] == r["median"] == r["p90"] == r["max"] == 0.0
    straight = regret_from_arena("straight", "optimal", 30, seed=3)["regret"]
    assert straight["mean"] > 0.0 and straight["max"] > 0.0


def test_a_best_response_beats_the_frozen_untrained_opponent():
    config = GuardTrainingConfig(learn="both", learner="fql", epochs=40, runs=1)
    rb_zero = np.zeros((225, 8))
    seq = np.random.SeedSequence(11)
    games = config.games()
    test = (Pose(5.0, 5.0, 0.0), Pose(5.0, 25.0, 0.0))
    greedy = config.guard_greedy()

    def untrained(rng_seed):  # a zero invader against the zero guard
        rng = np.random.default_rng(rng_seed)
        return games.play(
            LEARNING_INVADER, *test, (rb_zero.copy(),), greedy, rng, (rb_zero.copy(),), greedy, rng
        )[2]

    base = np.mean([untrained(s) for s in range(3)])
    invader_tables = train_response(config, (rb_zero,), "guard", seq)
    guard_tables = train_response(config, (rb_zero,), "invader", seq)
    rng = np.random.default_rng(0)
    invader_br = games.play(
        LEARNING_INVADER, *test, (rb_zero.copy(),), greedy, rng, invader_tables, greedy, rng
    )[2]
    guard_br = games.play(
        LEARNING_INVADER, *test, guard_tables, greedy, rng, (rb_zero.copy(),), greedy, rng
    )[2]
    assert invader_br < base  # the trained invader gets closer to the territory
    assert guard_br > base  # the trained guard keeps the random invader further off
    assert np.count_nonzero(rb_zero) == 0  # the frozen table is copied, never changed


def test_train_a_guard_and_play_its_table(run_cli, tmp_path):
    out = tmp_path / "g"
    code, text, err = run_cli(
        ["train", "--learn", "guard", "--learner", "facl", "--invader", "ne-r", "--runs", 2,
         "--epochs", 3, "--out", out, "--json"]
    )  # fmt: skip
    assert code == 0, err
    s = json.loads(text)
    assert s["learn"] == "guard" and s["invader"] == "ne-r" and len(s["final_payoffs"]) == 2
    assert s["interval"]["n"] == 2 and "irrational" in s["prior"]
    table = load_qtable(out / "guard-00.npz", role="guard")
    assert table.meta["role"] == "guard" and table.meta["frame"] == "relative"
    code, _, err = run_cli(["evaluate", "--qtable", out / "guard-00.npz", "--guard", "optimal"])
    assert code == 2 and "a table of the guard" in err and len(err.strip().splitlines()) == 1
    code, text, err = run_cli(
        ["evaluate", "--invader", "ne", "--guard", "table", "--guard-qtable", out / "guard-00.npz",
         "--games", 1, "--out", tmp_path / "e", "--json", "--workers", 1]
    )  # fmt: skip
    assert code == 0, err
    assert json.loads(text)["guard"] == "table"
    code, text, err = run_cli(
        ["play", "--guard", "table", "--guard-qtable", out / "guard-00.npz", "--out",
         tmp_path / "p", "--json"]
    )  # fmt: skip
    assert code == 0, err
    assert json.loads(text)["guard_qtable"].endswith("guard-00.npz")


def test_the_anywhere_guard_learns_global_headings_on_aimed_inputs(run_cli, tmp_path):
    # No analytic prior: a zero actor of global headings, its angle input aimed at M*, the
    # circular output; its table file keeps all three, and the league plays it.
    out = tmp_path / "g"
    code, text, err = run_cli(
        ["train", "--learn", "guard", "--preset", "anywhere", "--runs", 1, "--epochs", 5,
         "--out", out, "--json"]
    )  # fmt: skip
    assert code == 0, err
    s = json.loads(text)
    assert "global heading 0" in s["prior"] and "analytic" not in s["prior"]
    table = load_qtable(out / "guard-00.npz", role="guard")
    assert table.meta["frame"] == "global"
    assert (table.facl.inputs, table.facl.defuzz, table.facl.init) == (
        "radius-aware", "circular", "zero",
    )  # fmt: skip
    assert np.count_nonzero(table.actor) > 0
    code, text, err = run_cli(
        ["league", "--invaders", "ne", "--guards", f"optimal-r,{out / 'guard-00.npz'}",
         "--starts", "test", "--out", tmp_path / "l", "--json"]
    )  # fmt: skip
    assert code == 0, err
    played = {c["guard"] for c in json.loads(text)["cells"] if c["invader"] == "ne"}
    assert str(out / "guard-00.npz") in played and "optimal-r" in played
    # With both sides learning, the invader is the anywhere invader (its decays stretched to
    # the guard's epochs: the same exploration at the end of the run).
    config = guard_preset("anywhere", learn="both")
    invader = preset("anywhere")
    assert (config.invader_facl.inputs, config.invader_facl.defuzz) == ("radius-aware", "circular")
    assert config.invader_facl.init == "zero" and config.epochs > invader.epochs
    end = invader.facl.schedule.at(invader.epochs)
    assert config.invader_facl.schedule.at(config.epochs) == pytest.approx(end, rel=1e-6)


def test_train_both_reports_exploitability(run_cli, tmp_path):
    code, text, err = run_cli(
        ["train", "--learn", "both", "--runs", 2, "--epochs", 3, "--br-seeds", 1,
         "--out", tmp_path / "b", "--json"]
    )  # fmt: skip
    assert code == 0, err
    summary = json.loads(text, parse_constant=lambda c: pytest.fail(f"not JSON: {c}"))
    ex = summary["exploitability"]
    assert ex["best_responses_per_run"] == 1 and set(ex) >= {"test", "arena", "runs"}
    for name, n_starts in (("test", 1), ("arena", 200)):
        rec = ex[name]
        assert rec["n_starts"] == n_starts
        for side in ("guard", "invader", "nash_conv"):
            assert len(rec[side]["per_run"]) == 2 and min(rec[side]["per_run"]) >= 0.0
        for side in ("guard", "invader"):
            assert sum(rec[side]["by"].values()) == pytest.approx(1.0)
        # NashConv is the sum of the two, run by run (each the mean over starts).
        runs = (rec[k]["per_run"] for k in ("guard", "invader", "nash_conv"))
        for g, i, nc in zip(*runs, strict=True):
            assert nc == pytest.approx(g + i)
    # The frozen pairs are files: the league replays the analytic responses' gains.
    run0 = ex["runs"][0]
    code, text, err = run_cli(
        ["league", "--invaders", run0["invader_table"], "--guards", run0["guard_table"],
         "--starts", "test", "--out", tmp_path / "l", "--json"]
    )  # fmt: skip
    assert code == 0, err
    cell = {(c["invader"], c["guard"]): c["mean"] for c in json.loads(text)["cells"]}
    inv, grd = run0["invader_table"], run0["guard_table"]
    co = cell[(inv, grd)]
    analytic_gain_g = co - min(cell[(a, grd)] for a in ("ne", "ne-r", "straight"))
    analytic_gain_i = max(cell[(inv, g)] for g in ("optimal", "optimal-r", "irrational")) - co
    assert ex["test"]["guard"]["per_run"][0] >= max(analytic_gain_g, 0.0) - 1e-9
    assert ex["test"]["invader"]["per_run"][0] >= max(analytic_gain_i, 0.0) - 1e-9
    # Both sides' learning curve (one test game, both learners) in one figure.
    assert (tmp_path / "b" / "learning_curves.png").stat().st_size > 10_000
    # The co-learning curve: the pair before learning and after every epoch here (3 < 8
    # points); its last point is the final pair against the analytic responses alone, so the
    # reported exploitability (trained responses added) is never below it.
    curve = summary["co_learning_curve"]
    assert curve["epochs"] == [0, 1, 2, 3]
    for name in ("test", "arena"):
        for side in ("guard", "invader", "nash_conv"):
            rows = zip(ex[name][side]["per_run"], curve[name][side]["per_run"], strict=True)
            for run, last in rows:
                assert len(last) == 4 and run >= last[-1] - 1e-9 and min(last) >= 0.0
    assert (tmp_path / "b" / "exploitability_curve.png").stat().st_size > 10_000
    assert summary["files"]["payoff_map"] == str(tmp_path / "b" / "payoff_map.png")
    assert (tmp_path / "b" / "payoff_map.png").stat().st_size > 10_000


def test_exploitability_of_a_constructed_pair_is_the_analytic_gain():
    """Zero tables on both sides: the NE invader and the optimal guard beat them; no trained
    response (one epoch) does better, so the exploitability is exactly the analytic gain."""
    config = GuardTrainingConfig(learn="both", learner="fql", epochs=1, runs=1, seed=7)
    zero = (np.zeros((225, 8)),)
    sim = GuardSimulation(0, np.zeros(1), np.zeros(1), zero, zero, None, 0)  # type: ignore[arg-type]
    ex = run_exploitability(config, sim, "test", br_seeds=1)
    inv_star, grd_star = pair_tables(config, sim)
    start = lg.start_set("test")
    invaders = [lg.Entrant("co", "invader", None, inv_star), *lg.analytic("invader")]
    guards = [lg.Entrant("co", "guard", None, grd_star), *lg.analytic("guard")]
    league = lg.play_league(invaders, guards, start, "test")
    p = league.payoffs[:, :, 0]
    gain_g, gain_i = p[0, 0] - p[1:, 0].min(), p[0, 1:].max() - p[0, 0]
    assert gain_g > 0.0 and gain_i > 0.0
    assert ex["guard"] == pytest.approx(gain_g) and ex["invader"] == pytest.approx(gain_i)
    assert ex["nash_conv"] == pytest.approx(gain_g + gain_i)
    assert set(ex["by_guard"]) <= {"ne", "ne-r", "straight"}
    assert set(ex["by_invader"]) <= {"optimal", "optimal-r", "irrational"}


def test_evaluate_from_arena_starts(run_cli, tmp_path):
    code, text, err = run_cli(
        ["evaluate", "--invader", "ne", "--guard", "optimal", "--starts", "arena", "--games", 20,
         "--out", tmp_path / "r", "--json"]
    )  # fmt: skip
    assert code == 0, err
    result = json.loads(text)
    assert result["n_starts"] == 20 and list(result["guards"]) == ["optimal", "optimal-r"]
    for r in result["guards"].values():
        # NE is its own benchmark; the best analytic invader per start is at least as good.
        assert r["to_benchmark"]["max"] == 0.0
        assert r["to_best_analytic"]["mean"] >= 0.0
        assert r["to_best_analytic"]["beats_every_analytic"] == 0.0
    assert result["guards"]["optimal"]["to_best_analytic"]["max"] > 0.0  # ne-r does better
    with (tmp_path / "r" / "regret.csv").open() as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == 40
    for row in rows:
        best = min(float(row[k]) for k in ("ne", "ne_r", "straight"))
        assert float(row["best_analytic"]) == best
        assert float(row["regret"]) == pytest.approx(float(row["payoff"]) - best, abs=1e-12)
    assert (tmp_path / "r" / "regret_map.png").stat().st_size > 10_000
    # Each analytic invader's column is its own: ne-r evaluated is the ne_r column.
    code, _, err = run_cli(
        ["evaluate", "--invader", "ne-r", "--guard", "optimal", "--starts", "contested",
         "--games", 5, "--out", tmp_path / "nr"]
    )  # fmt: skip
    assert code == 0, err
    with (tmp_path / "nr" / "regret.csv").open() as f:
        rows = list(csv.DictReader(f))
    assert all(row["ne_r"] == row["payoff"] for row in rows)
    assert any(row["straight"] != row["payoff"] for row in rows)


def test_regret_on_contested_is_the_arena_leagues_contested_starts(run_cli, tmp_path):
    # A table's regret over runs on contested (a subset of the arena league) is the same as
    # evaluating it on the contested set itself; the contested set is the first N when limited.
    from learning.experiments.judge.league import start_set
    from learning.experiments.judge.regret import judged_regret, runs_regret
    from learning.presets import preset
    from learning.train.run import run_training

    config = preset("paper", guard="optimal", runs=1, epochs=5, seed=4)
    table = config.table(run_training(config).simulations[0])
    over_runs = runs_regret([table], ("optimal",))
    alone = judged_regret(table, "contested", ("optimal",))
    assert over_runs["contested"]["n_starts"] == alone["n_starts"] == len(start_set("contested"))
    mean = over_runs["contested"]["optimal"]["to_best_analytic"]["mean"]["mean"]
    assert mean == pytest.approx(alone["guards"]["optimal"]["to_best_analytic"]["mean"])
    first = judged_regret(table, "contested", ("optimal",), games=7)
    assert [r[:6] for r in first["rows"]] == [r[:6] for r in alone["rows"][:7]]
    code, _, err = run_cli(
        ["evaluate", "--invader", "ne", "--guard", "optimal", "--starts", "contested", "--games",
         999, "--out", tmp_path / "bad"]
    )  # fmt: skip
    assert code == 2 and err.strip().endswith("give 1..124")
    assert len(err.strip().splitlines()) == 1 and not (tmp_path / "bad").exists()


def test_guard_options_refused_where_they_do_not_belong(run_cli, tmp_path):
    for args, flag in (
        (["train", "--guard", "optimal", "--invader", "ne"], "--invader"),
        (["train", "--learn", "guard", "--preset", "tuned-fql"], "--preset"),
        (["train", "--learn", "guard", "--curve-points", "3"], "--curve-points"),
        (["train", "--guard", "optimal", "--curve-points", "3"], "--curve-points"),
        (["train", "--learn", "guard", "--guard", "optimal"], "--guard"),
        (["play", "--guard", "table"], "--guard"),
        (["evaluate", "--guard", "optimal"], "--qtable"),
    ):
        code, _, err = run_cli([*args, "--out", tmp_path / "x"])
        assert code == 2 and err.count("\n") == 1 and flag in err, (args, err)


def test_a_run_trained_on_the_arena_reports_its_regret_there(run_cli, tmp_path):
    code, text, err = run_cli(
        ["train", "--guard", "optimal", "--preset", "paper", "--region", "arena", "--runs", 2,
         "--epochs", 3, "--out", tmp_path / "t", "--json"]
    )  # fmt: skip
    assert code == 0, err
    summary = json.loads(text)
    regret = summary["regret"]
    assert summary["files"]["regret_map"] == str(tmp_path / "t" / "regret_map.png")
    assert (tmp_path / "t" / "regret_map.png").read_bytes()[:4] == b"\x89PNG"
    assert regret["arena"]["n_starts"] == 200 and regret["contested"]["n_starts"] == 124
    for name in ("arena", "contested"):
        for guard in ("optimal", "optimal-r"):
            b = regret[name][guard]["to_best_analytic"]
            assert b["mean"]["n"] == 2 and 0.0 <= b["beats_every_analytic"]["mean"] <= 1.0
            # The best analytic invader per start is at least as good as NE there.
            assert b["mean"]["mean"] >= regret[name][guard]["to_benchmark"]["mean"]["mean"]
    code, text, _ = run_cli(
        ["train", "--guard", "optimal", "--preset", "paper", "--runs", 1, "--epochs", 2,
         "--out", tmp_path / "p", "--json"]
    )  # fmt: skip
    paper = json.loads(text)  # the paper's region: judged elsewhere
    assert code == 0 and "regret" not in paper and "regret_map" not in paper["files"]


def test_an_online_session_with_both_sides_learning_reports_its_exploitability(run_cli, tmp_path):
    out = tmp_path / "s"
    code, text, err = run_cli(
        ["online", "--learn", "both", "--learner", "facl", "--backend", "kinematic", "--games", 6,
         "--br-seeds", 1, "--judge-starts", "test", "--out", out, "--json"]
    )  # fmt: skip
    assert code == 0, err
    ex = json.loads(text)["exploitability"]
    assert json.loads((out / "summary.json").read_text())["exploitability"] == ex
    assert list(ex) == ["best_responses_per_run", "test", "runs", "judged_on"]
    run = ex["runs"][0]
    # The session's own table files replay it: at least every analytic strategy's gain.
    code, text, err = run_cli(
        ["league", "--invaders", f"ne,{run['invader_table']}", "--guards",
         f"optimal,{run['guard_table']}", "--starts", "test", "--out", tmp_path / "l", "--json"]
    )  # fmt: skip
    assert code == 0, err
    cell = {(c["invader"], c["guard"]): c["mean"] for c in json.loads(text)["cells"]}
    inv, grd = run["invader_table"], run["guard_table"]
    co = cell[(inv, grd)]
    gain_g = max(co - cell[(a, grd)] for a in ("ne", "ne-r", "straight"))
    gain_i = max(cell[(inv, g)] for g in ("optimal", "optimal-r", "irrational")) - co
    assert ex["test"]["guard"]["per_run"][0] >= max(gain_g, 0.0) - 1e-9
    assert ex["test"]["invader"]["per_run"][0] >= max(gain_i, 0.0) - 1e-9
    code, _, err = run_cli(
        ["online", "--guard", "optimal", "--br-seeds", 1, "--out", tmp_path / "x"]
    )  # fmt: skip
    assert code == 2 and "--br-seeds: only with --learn both" in err


def test_snapshots_copy_the_tables_and_change_no_game():
    from learning.train.guard import snapshot_epochs

    config = guard_preset("improved", learn="both", runs=2, epochs=7, seed=3)
    plain = run_guard_simulations(config)
    kept = run_guard_simulations(config, snapshots=3)
    assert snapshot_epochs(7, 3) == (0, 2, 5, 7) and snapshot_epochs(2, 8) == (0, 1, 2)
    for a, b in zip(plain, kept, strict=True):
        assert not a.snapshots and [s.epoch for s in b.snapshots] == [0, 2, 5, 7]
        assert np.array_equal(a.test_payoffs, b.test_payoffs)
        last, first = b.snapshots[-1], b.snapshots[0]
        for x, y in zip((*a.guard, *a.invader), (*last.guard, *last.invader), strict=True):
            assert np.array_equal(x, y) and x is not y
        fresh = config.new_guard_tables(default_rule_base())
        assert all(np.array_equal(x, y) for x, y in zip(fresh, first.guard, strict=True))
