"""territory tune: the searches' spaces, objective, resumable studies, outputs and refusals."""

import csv
import json
import os
import subprocess
import sys
from dataclasses import replace
from datetime import datetime, timedelta

import numpy as np
import optuna
import pytest
from optuna.trial import TrialState

from learning.experiments.online.config import ONLINE_AC_SCHEDULE
from learning.experiments.tune.search import (
    Budget,
    default_storage,
    evaluate,
    open_storage,
    reap_dead_trials,
    start_pairs,
    tune,
)
from learning.experiments.tune.spaces import SPACES, guard_config, online_schedule
from learning.presets import TUNING, guard_preset, preset
from sim.core.starts import ARENA_REGION

TINY = {"runs": 1, "epochs": 5, "starts": 2}


def _study(out, name):
    return optuna.load_study(study_name=name, storage=open_storage(default_storage(out)))


def _rows(out):
    with open(out / "trials.csv", newline="") as fh:
        return list(csv.DictReader(fh))


def test_spaces_hold_the_shipped_settings_and_rebuild_them():
    assert SPACES["tuned-fql"].seeds == TUNING["tuned-fql"].seeds
    assert SPACES["facl"].seeds == (11, 12, 13)
    assert SPACES["facl-online"].seeds == TUNING["improved-online"].seeds
    for space in SPACES.values():
        shipped = space.shipped()
        assert set(shipped) == set(space.names)
        for p in space.params:
            assert p.contains(shipped[p.name]), (space.name, p.name)
            # Both ends of every range make a valid setting: no trial is ever invalid.
            space.build({**shipped, p.name: p.low})
            space.build({**shipped, p.name: p.high})
    assert SPACES["tuned-fql"].build(SPACES["tuned-fql"].shipped()) == preset("tuned-fql")
    assert SPACES["facl"].build(SPACES["facl"].shipped()) == preset("improved")
    assert SPACES["facl-arena"].build(SPACES["facl-arena"].shipped()) == preset("improved-arena")
    assert SPACES["facl-arena"].seeds == TUNING["improved-arena"].seeds
    anywhere = SPACES["facl-anywhere"]
    assert anywhere.build(anywhere.shipped()) == preset("anywhere")
    assert anywhere.seeds == TUNING["anywhere"].seeds[:3]
    assert SPACES["facl-guard"].build(SPACES["facl-guard"].shipped()) == guard_preset("improved")
    assert SPACES["facl-guard"].seeds == TUNING["improved-guard"].seeds
    prior = SPACES["facl-guard-prior"]
    assert prior.build(prior.shipped()) == guard_preset("anywhere-prior")
    assert prior.seeds == TUNING["anywhere-prior-guard"].seeds
    anywhere = SPACES["facl-guard-anywhere"]
    assert anywhere.build(anywhere.shipped()) == guard_preset("anywhere")
    assert anywhere.seeds == TUNING["anywhere-guard"].seeds[:3]
    prior = SPACES["facl-anywhere-prior"]
    assert prior.build(prior.shipped()) == preset("anywhere-prior")
    assert prior.seeds == TUNING["anywhere-prior"].seeds
    assert online_schedule(SPACES["facl-online"].shipped()) == ONLINE_AC_SCHEDULE
    changed = SPACES["facl"].build({**SPACES["facl"].shipped(), "lam": 0.5})
    assert changed.facl.lam == 0.5 and changed != preset("improved")


def test_the_arena_space_trains_and_judges_from_anywhere_never_from_the_league_set():
    from learning.experiments.judge.league import start_set

    config = SPACES["facl-arena"].build(SPACES["facl-arena"].shipped())
    assert config.region == ARENA_REGION
    pairs = start_pairs(44, 50, config.region)
    assert max(i.x for i, _ in pairs) > 15 or max(i.y for i, _ in pairs) > 15  # not the paper's
    league = {(round(s.invaders[0].x, 9), round(s.invaders[0].y, 9)) for s in start_set("arena")}
    assert not league & {(round(i.x, 9), round(i.y, 9)) for i, _ in pairs}


def test_a_guards_value_is_its_shortfall_to_the_optimal_guard():
    from learning.experiments.tune.search import TIES_STREAM, guard_value
    from learning.train.guard import fixed_payoff, guard_payoffs, run_guard_simulation
    from learning.train.guard import simulation_seeds as guard_seeds

    config = replace(guard_config(SPACES["facl-guard"].shipped()), seed=41, runs=1, epochs=10)
    pairs = start_pairs(41, 3)
    seed = guard_seeds(config)[0]
    value = guard_value(config, 0, seed, pairs)
    sim = run_guard_simulation(config, 0, guard_seeds(config)[0])
    rng = np.random.default_rng([41, TIES_STREAM, 0])
    learned = guard_payoffs(config, sim.guard, "ne", pairs, rng)
    optimal = [fixed_payoff("ne", "optimal", (i.x, i.y), (g.x, g.y)) for i, g in pairs]
    assert value == pytest.approx(float(np.mean(np.subtract(optimal, learned))), abs=1e-12)


def test_a_prior_guards_value_is_its_shortfall_to_optimal_r_against_both_invaders():
    from learning.experiments.tune.search import TIES_STREAM
    from learning.train.guard import fixed_payoff, guard_payoffs, run_guard_simulation
    from learning.train.guard import simulation_seeds as guard_seeds

    space = SPACES["facl-guard-prior"]
    budget = Budget(runs=1, epochs=6, starts=5)
    value = evaluate(space, space.shipped(), (51,), budget).value
    config = replace(space.build(space.shipped()), seed=51, runs=1, epochs=6)
    pairs = start_pairs(51, 5, config.region)
    sim = run_guard_simulation(config, 0, guard_seeds(config)[0])
    shortfalls = []
    for inv in ("ne", "ne-r"):
        rng = np.random.default_rng([51, TIES_STREAM, 0])
        learned = guard_payoffs(config, sim.guard, inv, pairs, rng)
        prior = [fixed_payoff(inv, "optimal-r", (i.x, i.y), (g.x, g.y)) for i, g in pairs]
        shortfalls.append(np.subtract(prior, learned))
    assert value == pytest.approx(float(np.mean(shortfalls)), abs=1e-12)


def test_start_pairs_come_from_the_training_region_and_the_seed():
    pairs = start_pairs(11, 8)
    assert len(pairs) == 8
    for invader, guard in pairs:
        assert 6 <= invader.x <= 10 and 6 <= invader.y <= 15
        assert 0 <= guard.x <= 10 and 20 <= guard.y <= 30
    assert start_pairs(11, 8) == pairs
    assert start_pairs(12, 8) != pairs


@pytest.mark.parametrize(
    "name", ["tuned-fql", "facl", "facl-arena", "facl-guard", "facl-guard-prior", "facl-online"]
)
def test_objective_is_deterministic(name):
    space = SPACES[name]
    # The NE invader reaches from most of the region's starts whatever the guard: a guard's
    # value needs a start it is contested from (the 4th of seeds 41 and 42).
    budget = Budget(runs=2, epochs=20, starts=6 if space.kind == "guard" else 3)
    params = space.shipped()
    first = evaluate(space, params, space.seeds[:2], budget)
    again = evaluate(space, params, space.seeds[:2], budget, threads=2)
    np.testing.assert_array_equal(first.values, again.values)
    expected = (2,) if space.kind == "online" else (2, budget.runs)
    assert first.values.shape == expected
    assert np.all(np.isfinite(first.values))
    # A payoff is positive; a guard's shortfall to the optimal guard may be of either sign.
    assert first.value > 0 or space.kind == "guard"
    # Other parameters give another value: the objective does look at them.
    other = {p.name: p.low for p in space.params}
    assert evaluate(space, other, space.seeds[:2], budget).value != first.value


@pytest.mark.parametrize("name", ["tuned-fql", "facl", "facl-online"])
def test_a_four_trial_study_writes_its_outputs(tmp_path, name):
    space = SPACES[name]
    budget = {} if space.kind == "online" else TINY
    summary = tune(name, tmp_path, trials=4, workers=1, seed=3, **budget)
    for f in ("tune.json", "trials.csv", "history.png", "tune.db"):
        assert (tmp_path / f).is_file(), f
    assert (tmp_path / "history.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    stored = json.loads((tmp_path / "tune.json").read_text())
    assert stored["trials_complete"] == 4 and stored["space"] == name
    assert stored["tuning_seeds"] == list(space.seeds)
    assert stored["evaluation_seeds"] == [100, 101, 102]
    rows = _rows(tmp_path)
    assert [r["state"] for r in rows] == ["COMPLETE"] * 4
    assert set(space.names) <= set(rows[0])
    values = [float(r["value"]) for r in rows]
    assert stored["best"]["tuning_value"] == min(values)
    best = rows[values.index(min(values))]
    for p in space.params:
        assert p.low <= stored["best"]["params"][p.name] <= p.high
        assert float(best[p.name]) == stored["best"]["params"][p.name]
    # The evaluation re-run: the best trial's parameters on the evaluation seeds.
    n = 3 if space.kind == "online" else 3 * TINY["runs"]
    for who in ("best", "shipped"):
        ev = stored["evaluation"][who]
        assert ev["n"] == n and ev["seeds"] == [100, 101, 102]
        assert ev["ci_low"] <= ev["mean"] <= ev["ci_high"]
    diff = stored["evaluation"]["difference"]
    ev = stored["evaluation"]
    assert diff["n"] == n
    assert diff["mean"] == pytest.approx(ev["best"]["mean"] - ev["shipped"]["mean"], abs=1e-12)
    b = Budget(**TINY) if budget else None
    again = evaluate(space, stored["best"]["params"], (100, 101, 102), b)
    assert again.value == pytest.approx(stored["evaluation"]["best"]["mean"], rel=1e-12)
    shipped = evaluate(space, space.shipped(), space.seeds, b).value
    assert stored["shipped"]["tuning_value"] == pytest.approx(shipped, rel=1e-12)
    assert summary["trials_complete"] == 4


def test_resume_fails_a_trial_left_running_and_completes_the_study(tmp_path):
    tune("facl", tmp_path, trials=2, workers=1, **TINY)
    study = _study(tmp_path, "facl")
    orphan = study.ask()  # started, never told: what a killed process leaves behind
    orphan_params = orphan.number
    assert study.trials[orphan_params].state == TrialState.RUNNING
    summary = tune("facl", tmp_path, trials=4, workers=1, resume=True)
    study = _study(tmp_path, "facl")
    states = {t.number: t.state for t in study.trials}
    assert states[orphan_params] == TrialState.FAIL
    assert sum(s == TrialState.COMPLETE for s in states.values()) == 4
    assert TrialState.RUNNING not in states.values()
    assert summary["trials_complete"] == 4 and summary["trials_failed"] == 1
    assert summary["budget"] == {**TINY, "grid": False}  # the stored budget, not the defaults
    rows = _rows(tmp_path)
    assert [r["state"] for r in rows].count("FAIL") == 1
    assert [r["state"] for r in rows].count("COMPLETE") == 4
    # Resuming a finished study runs no trial and writes the same figures.
    again = tune("facl", tmp_path, trials=4, workers=1, resume=True)
    assert len(_study(tmp_path, "facl").trials) == len(study.trials)
    assert again["best"] == summary["best"] and again["evaluation"] == summary["evaluation"]


def test_resume_measures_a_shipped_setting_changed_since_again(tmp_path, monkeypatch):
    first = tune("facl", tmp_path, trials=1, workers=1, **TINY)
    space = SPACES["facl"]
    changed = {**space.shipped(), "actor_rate0": 0.3, "sigma0": 0.9}
    monkeypatch.setitem(SPACES, "facl", replace(space, shipped=lambda: changed))
    again = tune("facl", tmp_path, trials=1, workers=1, resume=True)
    assert again["shipped"]["params"] == changed
    assert again["shipped"]["tuning_value"] != first["shipped"]["tuning_value"]
    assert again["best"] == first["best"]


def test_reap_fails_only_trials_no_live_process_will_finish(tmp_path):
    tune("tuned-fql", tmp_path, trials=1, workers=1, **TINY)
    study = _study(tmp_path, "tuned-fql")
    gone = subprocess.run(
        [sys.executable, "-c", "import os; print(os.getpid())"],
        text=True,
        capture_output=True,
        check=True,
    )
    dead_pid = int(gone.stdout)
    from learning.experiments.tune.search import this_process

    me = this_process()
    live = study.ask()
    live.set_user_attr("process", me)
    dead = study.ask()
    dead.set_user_attr("process", {**me, "pid": dead_pid, "token": "1"})
    reused = study.ask()  # this pid, but another process's start time: a reused pid
    reused.set_user_attr("process", {**me, "token": "0"})
    elsewhere = study.ask()
    elsewhere.set_user_attr("process", {**me, "host": me["host"] + "-other"})
    unowned = study.ask()
    failed = reap_dead_trials(study, before=datetime.now() + timedelta(seconds=5))
    assert sorted(failed) == sorted([dead.number, reused.number, unowned.number])
    states = {t.number: t.state for t in study.trials}
    assert states[live.number] == TrialState.RUNNING
    assert states[elsewhere.number] == TrialState.RUNNING
    # A trial without a process that started after the command did is left alone.
    young = study.ask()
    assert reap_dead_trials(study, before=datetime.now() - timedelta(hours=1)) == []
    assert study.trials[young.number].state == TrialState.RUNNING


def test_timeout_stops_a_study_and_resume_finishes_it(tmp_path):
    summary = tune("facl", tmp_path, trials=500, workers=1, timeout=3.0, **TINY)
    assert 1 <= summary["trials_complete"] < 500
    assert json.loads((tmp_path / "tune.json").read_text())["trials_complete"] == len(
        [r for r in _rows(tmp_path) if r["state"] == "COMPLETE"]
    )
    more = summary["trials_complete"] + 2
    assert tune("facl", tmp_path, trials=more, workers=1, resume=True)["trials_complete"] == more


@pytest.mark.slow
def test_parallel_workers_stop_at_exactly_the_requested_trials(tmp_path):
    summary = tune("facl", tmp_path, trials=3, workers=2, seed=5, **TINY)
    study = _study(tmp_path, "facl")
    complete = [t for t in study.trials if t.state == TrialState.COMPLETE]
    assert len(complete) == 3 == summary["trials_complete"]
    assert {t.user_attrs["worker"] for t in study.trials} == {0, 1}
    assert all(t.state != TrialState.RUNNING for t in study.trials)


def test_cli_runs_a_study_and_prints_both_evaluation_lines(run_cli, tmp_path):
    out = tmp_path / "t"
    args = ["tune", "--space", "tuned-fql", "--trials", 2, "--workers", 1, "--out", out]
    args += ["--runs", 1, "--epochs", 5, "--starts", 2]
    code, stdout, stderr = run_cli(args)
    assert code == 0, stderr
    assert "best (trial" in stdout and "shipped tuned-fql" in stdout
    assert "alpha0" in stdout and "evaluation on seeds 100, 101, 102" in stdout
    assert "best - shipped, table by table: " in stdout
    assert stderr.count("tune tuned-fql: trial ") == 2  # a line per finished trial
    code, stdout, stderr = run_cli([*args, "--resume", "--trials", 3, "--json"])
    assert code == 0, stderr
    summary = json.loads(stdout)
    assert summary["trials_complete"] == 3
    assert summary["budget"] == {"runs": 1, "epochs": 5, "starts": 2, "grid": False}
    assert json.loads((out / "tune.json").read_text())["best"] == summary["best"]


def test_the_grids_that_chose_a_preset_hold_it():
    arena, guard = SPACES["facl-arena"], SPACES["facl-guard"]
    assert len(arena.grid) == 8 and len(guard.grid) == 27
    assert not SPACES["facl"].grid and not SPACES["tuned-fql"].grid
    prior, guard_prior = SPACES["facl-anywhere-prior"], SPACES["facl-guard-prior"]
    assert len(prior.grid) == 8 and len(guard_prior.grid) == 16
    assert guard_prior.grid_epochs(guard_prior.shipped()) == guard_preset("anywhere-prior").epochs
    assert prior.grid_epochs(prior.shipped()) == preset("anywhere-prior").epochs
    for space in (arena, guard, prior, guard_prior, SPACES["facl-anywhere"]):
        shipped = space.shipped()
        assert sum(all(pt[n] == shipped[n] for n in space.names) for pt in space.grid) == 1
    # improved-arena's point carries the preset's own epochs.
    assert arena.grid_epochs(arena.shipped()) == preset("improved-arena").epochs == 1200
    assert guard.grid_epochs(guard.shipped()) is None


def test_a_grid_point_with_its_own_epochs_trains_that_long():
    point = {"actor_rate0": 0.1, "decay": 0.998}
    space = replace(SPACES["facl-arena"], grid=({**point, "epochs": 3},))
    seeds = space.seeds[:1]
    own = evaluate(space, point, seeds, Budget(runs=1, epochs=5, starts=2, grid=True))
    assert own.value == evaluate(space, point, seeds, Budget(runs=1, epochs=3, starts=2)).value
    assert own.value != evaluate(space, point, seeds, Budget(runs=1, epochs=5, starts=2)).value
    with pytest.raises(ValueError, match="outside the range"):
        replace(space, grid=({"actor_rate0": 0.9, "decay": 0.998},))


def test_a_grid_study_plays_every_point_once(tmp_path):
    space = SPACES["facl-guard"]
    summary = tune("facl-guard", tmp_path, grid=True, workers=2, runs=1, epochs=2, starts=2)
    rows = _rows(tmp_path)
    assert summary["trials_complete"] == len(rows) == 27
    assert summary["sampler"] == {"name": "grid", "points": 27}
    played = sorted(tuple(float(r[n]) for n in space.names) for r in rows)
    assert played == sorted(tuple(pt[n] for n in space.names) for pt in space.grid)
    best = min(rows, key=lambda r: float(r["value"]))
    assert summary["best"]["tuning_value"] == float(best["value"])


@pytest.mark.parametrize(
    ("extra", "names"),
    [
        (["--trials", "0"], "--trials"),
        (["--space", "nope"], "--space"),
        (["--storage", "nope://x/y"], "--storage"),
        (["--storage", "not a url"], "--storage"),
        (["--storage", "sqlite://"], "--storage"),
        (["--timeout", "0"], "--timeout"),
        (["--workers", "0"], "--workers"),
        (["--runs", "0"], "--runs"),
        (["--epochs", "1000000"], "--epochs"),
        (["--seed", "-1"], "--seed"),
        (["--seed", str(2**40)], "--seed"),
        (["--resume"], "--resume"),
        (["--space", "facl-online", "--runs", "2"], "--runs"),
        (["--grid"], "--grid"),
        (["--space", "facl-guard", "--grid", "--trials", "3"], "--trials"),
    ],
)
def test_bad_input_is_refused_in_one_line(run_cli, tmp_path, extra, names):
    out = tmp_path / "t"
    code, stdout, stderr = run_cli(["tune", "--space", "facl", "--out", out, *extra])
    assert stdout == ""
    assert code == 2
    assert names in stderr and "Traceback" not in stderr
    assert len(stderr.strip().splitlines()) == 1
    assert not out.exists()


def test_an_existing_study_is_refused_without_resume(run_cli, tmp_path, capsys):
    out = tmp_path / "t"
    tune("facl", out, trials=1, workers=1, **TINY)
    capsys.readouterr()
    before = {p.name: p.stat().st_mtime_ns for p in out.iterdir()}
    code, _, stderr = run_cli(["tune", "--space", "facl", "--out", out, "--trials", 1])
    assert code == 2 and "--resume" in stderr and "--out" in stderr
    assert len(stderr.strip().splitlines()) == 1
    # Another budget than the stored study's is refused too: its values would not compare.
    code, _, stderr = run_cli(["tune", "--space", "facl", "--out", out, "--resume", "--runs", 2])
    assert code == 2 and "--runs" in stderr and "was run with --runs 1" in stderr
    # A study in another storage: the storage is named.
    url = default_storage(out)
    code, _, stderr = run_cli(
        ["tune", "--space", "facl", "--out", tmp_path / "u", "--storage", url, "--trials", 1]
    )
    assert code == 2 and "--storage" in stderr and "--resume" in stderr
    assert not (tmp_path / "u").exists()
    assert {p.name: p.stat().st_mtime_ns for p in out.iterdir()} == before


@pytest.mark.slow
def test_a_running_worker_dies_with_its_parent(tmp_path, orphans_after_kill):
    argv = [sys.executable, "-m", "learning.cli", "tune", "--space", "facl", "--trials", "50"]
    argv += ["--workers", "2", "--out", str(tmp_path / "t"), "--runs", "2", "--epochs", "300"]
    assert orphans_after_kill(argv, os.getcwd()) == set()
    # The killed study resumes: the trials the dead workers left are failed, not counted.
    summary = tune("facl", tmp_path / "t", trials=1, workers=1, resume=True)
    assert summary["trials_complete"] >= 1
    assert summary["trials_running"] == 0
