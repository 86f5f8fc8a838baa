"""Training (train-test): determinism, independence from the number of workers, the CLI."""

import csv
import json

import numpy as np
import pytest

from learning.cli import main
from learning.presets import preset
from learning.qtable import load_qtable
from learning.train.config import TrainingConfig
from learning.train.invader import reach_test
from learning.train.run import run_training

SMALL = TrainingConfig(guard="optimal", runs=3, epochs=12, seed=5)


def test_a_seeded_study_is_deterministic_and_worker_independent():
    a = run_training(SMALL, workers=1)
    b = run_training(SMALL, workers=2)
    assert np.array_equal(a.curves, b.curves)
    for sa, sb in zip(a.simulations, b.simulations, strict=True):
        assert np.array_equal(sa.q, sb.q)
    # Independent streams: the runs differ from one another.
    assert not np.array_equal(a.simulations[0].q, a.simulations[1].q)


def test_a_different_seed_gives_a_different_study():
    a = run_training(SMALL, workers=2)
    b = run_training(TrainingConfig(guard="optimal", runs=3, epochs=12, seed=6), workers=2)
    assert not np.array_equal(a.curves, b.curves)


def test_summary_benchmarks():
    s = run_training(SMALL, workers=2).summary()
    assert s["ne_payoff"] == pytest.approx(3.9762474329310216)
    assert len(s["final_payoffs"]) == 3
    assert s["mean"] == pytest.approx(np.mean(s["final_payoffs"]))
    assert s["reach_test"]["of"] == 3


def test_config_round_trip():
    cfg = preset("paper", guard="irrational", runs=2, defuzz="circular")
    assert TrainingConfig.from_dict(json.loads(json.dumps(cfg.to_dict()))) == cfg


def test_train_cli_writes_the_study(run_cli, tmp_path, capsys):
    out = tmp_path / "study"
    train = ["train", "--guard", "optimal", "--runs", "2", "--epochs", "10", "--seed", "1"]
    train += ["--out", str(out), "--json"]
    code, stdout, stderr = run_cli(
        train,
    )
    assert code == 0
    assert stderr == ""  # no progress bar when stderr is not a terminal
    s = json.loads(stdout)
    for key in ("mean", "std", "final_payoffs", "ne_payoff", "qtables", "wall_s"):
        assert key in s
    assert sorted(p.relative_to(out).as_posix() for p in out.rglob("*.npz")) == [
        "run-00/qtable.npz",
        "run-01/qtable.npz",
    ]
    assert s["qtables"] == [str(out / "run-00/qtable.npz"), str(out / "run-01/qtable.npz")]
    rows = list(csv.DictReader(open(out / "test_payoffs.csv")))
    assert len(rows) == 20 and {r["run"] for r in rows} == {"0", "1"}
    for name in ("first_test_epoch.png", "final_test_epoch.png", "payoff_curve.png"):
        assert (out / name).stat().st_size > 10_000
    assert json.loads((out / "summary.json").read_text())["mean"] == s["mean"]
    table = load_qtable(out / "run-01/qtable.npz")
    assert table.meta["epochs"] == 10 and table.meta["seed"] == 1 and table.meta["run"] == 1
    assert table.meta["training"]["guard"] == "optimal"
    # The train summary's reach test is exactly `territory play --invader fql ... 7,7`.
    code, stdout, _ = run_cli(
        [
            "play",
            "--invader",
            "fql",
            "--qtable",
            str(out / "run-01/qtable.npz"),
            "--invader-start",
            "7,7",
            "--out",
            str(tmp_path / "reach"),
            "--json",
        ],
    )
    assert code == 0
    assert json.loads(stdout)["payoff"] == s["reach_test"]["payoffs"][1]
    assert reach_test(table) == s["reach_test"]["payoffs"][1]
    # Same study again into the same directory: allowed, same numbers.
    code, stdout, _ = run_cli(
        train,
    )
    assert code == 0 and json.loads(stdout)["final_payoffs"] == s["final_payoffs"]


def test_train_refuses_a_directory_holding_a_different_study(run_cli, tmp_path, capsys):
    out = tmp_path / "study"
    base = ["train", "--guard", "optimal", "--runs", "2", "--epochs", "3", "--out", str(out)]
    assert run_cli(base)[0] == 0
    before = {p: p.stat().st_mtime_ns for p in out.rglob("*")}
    code, _, err = run_cli([*base, "--seed", "9"])
    assert code == 2 and "--out" in err and "different training run" in err
    assert err.count("\n") == 1
    assert {p: p.stat().st_mtime_ns for p in out.rglob("*")} == before
    code, _, _ = run_cli([*base[:4], "1", *base[5:], "--seed", "9", "--force"])
    assert code == 0
    assert sorted(p.parent.name for p in out.rglob("*.npz")) == ["run-00"]


def test_train_refuses_a_directory_of_other_files(run_cli, tmp_path, capsys):
    (tmp_path / "notes.txt").write_text("mine")
    code, _, err = run_cli(
        ["train", "--guard", "optimal", "--runs", "1", "--epochs", "2", "--out", str(tmp_path)],
    )
    assert code == 2 and "not a training run" in err
    assert [p.name for p in tmp_path.iterdir()] == ["notes.txt"]


@pytest.mark.parametrize(
    "extra, phrase",
    [
        (["--epochs", "0"], "--epochs"),
        (["--runs", "-2"], "--runs"),
        (["--runs", "two"], "--runs"),
        (["--alpha-decay", "0"], "--alpha-decay"),
        (["--gamma-decay", "1.5"], "--gamma-decay"),
        (["--epsilon-decay", "nan"], "--epsilon-decay"),
        (["--preset", "best"], "--preset"),
        (["--defuzz", "mean"], "--defuzz"),
        (["--seed", "-1"], "--seed"),
    ],
)
def test_train_bad_input(tmp_path, capsys, extra, phrase):
    out = tmp_path / "o"
    with pytest.raises(SystemExit) as exc:
        main(["train", "--guard", "optimal", "--out", str(out), *extra])
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert phrase in err and err.count("\n") == 1
    assert not out.exists()


def test_train_unknown_guard(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["train", "--guard", "sleepy"])
    assert exc.value.code == 2 and "--guard" in capsys.readouterr().err


def test_play_fql_needs_a_good_qtable(run_cli, tmp_path, capsys):
    code, _, err = run_cli(["play", "--invader", "fql", "--out", str(tmp_path / "a")])
    assert code == 2 and "--qtable" in err
    bad = tmp_path / "bad.npz"
    np.savez(bad, q=np.zeros((3, 3)))
    code, _, err = run_cli(
        ["play", "--invader", "fql", "--qtable", str(bad), "--out", str(tmp_path / "b")]
    )
    assert code == 2 and "bad.npz" in err and err.count("\n") == 1
    assert not (tmp_path / "a").exists() and not (tmp_path / "b").exists()


def test_median_run_is_the_representative_table():
    result = run_training(SMALL, workers=2)
    finals = result.final_payoffs
    k = result.median_run
    assert sum(v < finals[k] for v in finals) <= (len(finals) - 1) // 2
    assert sum(v > finals[k] for v in finals) <= len(finals) // 2
    assert result.summary()["median_run"] == k


def test_the_starting_table_is_what_a_simulation_starts_from():
    from learning.fuzzy import default_rule_base
    from learning.presets import preset

    for name in ("paper", "anywhere-prior"):
        config = preset(name)
        table = config.starting_table({"k": 1})
        fresh = config.new_tables(default_rule_base())
        assert type(table).__name__ == ("QTable" if config.learner == "fql" else "ACTable")
        assert np.array_equal(table.q if config.learner == "fql" else table.actor, fresh[0])
        assert table.meta == {"k": 1}
