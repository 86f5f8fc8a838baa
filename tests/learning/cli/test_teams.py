"""``--teams NvM`` on train, evaluate and online: refusals, and the team runs' files."""

import json

import pytest

from learning.fuzzy import default_rule_base
from learning.qtable import QTable, save_qtable

COMMANDS = {
    "train": ["train", "--guard", "optimal", "--runs", "1", "--epochs", "1"],
    "evaluate": ["evaluate", "--guard", "optimal", "--games", "1"],
    "online": ["online", "--guard", "optimal", "--backend", "kinematic", "--games", "1"],
}


@pytest.fixture(scope="module")
def table(tmp_path_factory):
    path = tmp_path_factory.mktemp("t") / "q.npz"
    save_qtable(path, QTable.zeros(rule_base=default_rule_base()))
    return path


@pytest.mark.parametrize("command", sorted(COMMANDS))
@pytest.mark.parametrize("teams", ["0v2", "9v1", "2x2"])
def test_bad_teams_are_one_line_refusals_naming_teams(run_cli, tmp_path, table, command, teams):
    args = [*COMMANDS[command], "--teams", teams, "--out", tmp_path / "o"]
    if command == "evaluate":
        args += ["--qtable", table]
    code, _, err = run_cli(args)
    assert code == 2 and err.count("\n") == 1 and "--teams" in err and teams in err
    assert not (tmp_path / "o").exists()


@pytest.mark.parametrize("command", ["train", "evaluate"])
def test_team_runs_on_the_robots_are_refused(run_cli, tmp_path, table, command):
    args = [*COMMANDS[command], "--teams", "2v2", "--backend", "physics", "--out", tmp_path / "o"]
    if command == "evaluate":
        args += ["--qtable", table]
    code, _, err = run_cli(args)
    assert code == 2 and err.count("\n") == 1 and "--backend" in err and "kinematic" in err


def test_team_guards_only(run_cli, tmp_path, table):
    # Every fixed guard has a team form (optimal-r too); a learned guard table has none.
    args = [*COMMANDS["evaluate"], "--teams", "2v2", "--qtable", table, "--out", tmp_path / "o"]
    code, _, err = run_cli([*args, "--guard", "table"])
    assert code == 2 and err.count("\n") == 1 and "--guard" in err and "irrational" in err
    assert "optimal-r" in err and not (tmp_path / "o").exists()


@pytest.mark.parametrize("command", sorted(COMMANDS))
def test_the_radius_aware_guard_team_runs(run_cli, tmp_path, table, command):
    out = tmp_path / "o"
    args = [*COMMANDS[command], "--teams", "2v1", "--guard", "optimal-r", "--out", out]
    if command == "train":
        args[args.index("--epochs") + 1] = "2"
    if command == "evaluate":
        args += ["--qtable", table]
    code, _, err = run_cli(args)
    assert code == 0, err
    summary = json.loads((out / "summary.json").read_text())
    assert summary["guard"] == "optimal-r"
    # The NE line is the pairwise-NE team against the radius-aware guards, from the same starts.
    from learning.train.team import team_benchmark

    ne = team_benchmark("2v1", "optimal-r")
    assert summary["ne_payoff"] == ne.team_payoff != team_benchmark("2v1", "optimal").team_payoff


def test_team_train_then_evaluate(run_cli, tmp_path):
    out = tmp_path / "train"
    code, _, err = run_cli([*COMMANDS["train"], "--teams", "2v1", "--epochs", "2", "--out", out])
    assert code == 0, err
    summary = json.loads((out / "summary.json").read_text())
    assert summary["teams"] == "2v1" and len(summary["final_reached"]) == 1
    assert set(summary["evaluation"]) == {"optimal", "irrational"}
    assert summary["ne_payoff"] > 0.0 and (out / "run-00" / "qtable.npz").is_file()
    assert (out / "test_payoffs.csv").read_text().startswith("run,epoch,payoff,reached\n")
    ev = tmp_path / "ev"
    code, _, err = run_cli(
        [*COMMANDS["evaluate"], "--teams", "3v2", "--qtable", out / "run-00" / "qtable.npz",
         "--games", "2", "--out", ev]
    )  # fmt: skip
    assert code == 0, err
    lines = (ev / "games.csv").read_text().splitlines()
    assert len(lines) == 3 and len(lines[1].split(",")[3].split()) == 3  # three invaders
    games = json.loads((ev / "summary.json").read_text())["invaders"]
    assert len(games) == 2 and len(games[0]) == 3
    assert games[0][0].keys() == {"outcome", "payoff", "steps"}


def test_play_the_radius_aware_team_pair(run_cli, tmp_path):
    from sim.team.game import CompiledTeamGames
    from sim.team.rules import TeamConfig

    out = tmp_path / "p"
    args = ["play", "--teams", "3v2", "--invader", "ne-r", "--guard", "optimal-r"]
    code, text, err = run_cli([*args, "--no-plot", "--json", "--out", out])
    assert code == 0, err
    summary = json.loads(text)
    rec = CompiledTeamGames().play(TeamConfig("3v2"), "ne-r", "optimal-r")
    assert (summary["payoff"], summary["reached"]) == (rec.team_payoff, rec.reached)
    assert summary["invader"] == "ne-r" and summary["guard"] == "optimal-r"
    assert "not a proven equilibrium" in summary["note"]
    code, _, err = run_cli([*args[:-1], "table", "--out", tmp_path / "q"])
    assert code == 2 and err.count("\n") == 1 and "--guard" in err and "optimal-r" in err
