"""The physics-facing commands: evaluate, play --backend/--record, online, reproduce."""

import json
import sys
from dataclasses import replace

import pytest
from PIL import Image

from learning.cli import main
from learning.experiments.paper.reproduce import QUICK, run_reproduce
from learning.presets import preset
from learning.qtable import QTable, save_qtable
from learning.train.run import run_training


@pytest.fixture(scope="module")
def qtable(tmp_path_factory):
    result = run_training(preset("paper", guard="optimal", runs=1, epochs=20))
    path = tmp_path_factory.mktemp("q") / "qtable.npz"
    save_qtable(path, QTable(result.simulations[0].q))
    return path


@pytest.mark.parametrize("backend", ["kinematic", "physics"])
def test_evaluate_json(run_cli, tmp_path, qtable, backend):
    code, out, err = run_cli(
        [
            "evaluate",
            "--qtable",
            qtable,
            "--guard",
            "optimal",
            "--games",
            2,
            "--backend",
            backend,
            "--out",
            tmp_path / "e",
            "--json",
        ],
    )
    assert code == 0 and err == ""
    s = json.loads(out)
    assert {"mean", "std", "payoffs", "outcomes"} <= s.keys()
    assert len(s["payoffs"]) == 2 and s["backend"] == backend
    assert (tmp_path / "e" / "trajectories.png").stat().st_size > 10_000
    if backend == "physics":  # jitter and tracker noise make the games differ
        assert s["payoffs"][0] != s["payoffs"][1]


def test_evaluate_is_deterministic(run_cli, tmp_path, capsys, qtable):
    args = [
        "evaluate",
        "--qtable",
        qtable,
        "--guard",
        "irrational",
        "--games",
        1,
        "--backend",
        "physics",
        "--seed",
        4,
        "--json",
    ]
    a = json.loads(run_cli([*args, "--out", tmp_path / "a"])[1])
    b = json.loads(run_cli([*args, "--out", tmp_path / "b"])[1])
    assert a["payoffs"] == b["payoffs"]


def test_robot_contact_on_the_command_line(run_cli, tmp_path, capsys):
    # The NE game on the robots: the touch rule ends it by contact, far from the territory.
    base = ["play", "--backend", "physics", "--json"]
    payoffs = {}
    for rule in ("pass", "capture"):
        code, out, _ = run_cli([*base, "--robot-contact", rule, "--out", tmp_path / rule])
        assert code == 0
        payoffs[rule] = json.loads(out)["payoff"]
    assert payoffs["pass"] < 4.3 and payoffs["capture"] > 4.8


@pytest.mark.slow
def test_play_physics_with_a_recording(run_cli, tmp_path, capsys):
    gif = tmp_path / "game.gif"
    code, out, err = run_cli(
        ["play", "--backend", "physics", "--record", gif, "--out", tmp_path / "p", "--json"]
    )
    assert code == 0 and err == ""
    s = json.loads(out)  # no PyBullet banner on stdout
    assert s["backend"] == "physics" and s["files"]["animation"] == str(gif)
    with Image.open(gif) as im:
        assert im.n_frames > 10 and im.size == (360, 360)


BAD = [
    (["play", "--backend", "mujoco"], "--backend"),
    (["play", "--backend", "physics", "--friction", "-1"], "--friction"),
    (["play", "--backend", "physics", "--position-noise", "-0.1"], "--position-noise"),
    (["play", "--backend", "physics", "--heading-noise", "nan"], "--heading-noise"),
    (["play", "--backend", "physics", "--latency", "200"], "--latency"),
    (["play", "--backend", "physics", "--wheel-separation", "0"], "--wheel-separation"),
    (["play", "--friction", "0.5"], "--friction"),
    (["play", "--backend", "physics", "--robot-contact", "touch"], "--robot-contact"),
    (["play", "--robot-contact", "capture"], "--robot-contact"),
    (["play", "--record", "x.png"], "--record"),
    (["evaluate", "--qtable", "missing.npz", "--guard", "optimal"], "missing.npz"),
    (["online", "--guard", "optimal", "--games", "0"], "--games"),
]


@pytest.mark.parametrize("args, phrase", BAD)
def test_bad_input(tmp_path, capsys, monkeypatch, args, phrase):
    monkeypatch.chdir(tmp_path)
    try:
        code = main(args)
    except SystemExit as exc:
        code = exc.code
    err = capsys.readouterr().err
    assert code == 2 and phrase in err and err.count("\n") == 1 and "Traceback" not in err
    assert not (tmp_path / "runs").exists()


def test_gui_without_a_display(run_cli, tmp_path, capsys, monkeypatch):
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    monkeypatch.setattr(sys, "platform", "linux")
    code, _, err = run_cli(["play", "--backend", "physics", "--gui", "--out", tmp_path / "g"])
    assert code == 2 and "--gui" in err and "display" in err
    assert not (tmp_path / "g").exists()


def test_online_cli_and_resume_refusals(run_cli, tmp_path, capsys, qtable):
    out = tmp_path / "s"
    base = ["online", "--guard", "optimal", "--backend", "kinematic", "--games", 3, "--out", out]
    code, stdout, _ = run_cli([*base, "--reference-qtable", qtable, "--json"])
    assert code == 0
    s = json.loads(stdout)
    assert s["games_played"] == 3 and s["reference_level"] is not None
    code, _, err = run_cli(base)  # a new session over an existing one
    assert code == 2 and "resume" in err
    code, _, err = run_cli([*base[:-1], tmp_path / "none", "--resume"])
    assert code == 2 and "nothing to resume" in err


@pytest.mark.slow
def test_reproduce_end_to_end_at_a_tiny_budget(tmp_path):
    tiny = replace(QUICK, runs=2, epochs=4, eval_games=1, touch_replicates=1)
    # Sets of different lengths (their levels summarise tails of 3 and 2 games).
    tiny = replace(tiny, online_optimal=3, online_irrational=2, br_seeds=1, regret_starts=4)
    lines = []
    report = run_reproduce(tmp_path / "r", budget=tiny, log=lines.append)
    assert len(report["headline"]) == 30 and report["quick"]
    assert report["headline"][13]["result"].startswith("actor-critic (improved)")
    assert report["seed"] == 100 and report["tuned_on_seed"] == []
    # Every paper claim is listed, whether it holds or not (its arithmetic: test_claims.py).
    keys = [c["key"] for c in report["checks"]]
    assert keys[:8] == ["ne", "fql_optimal", "reach_test", "fql_irrational", "lab_optimal",
                        "lab_irrational", "online_optimal", "online_irrational"]  # fmt: skip
    assert all(set(c) >= {"value", "interval", "tolerance", "holds"} for c in report["checks"])
    assert report["headline"][17]["result"].startswith("actor-critic online, zero actor")
    assert "frozen in" in report["headline"][11]["robots"]
    text = (tmp_path / "r" / "report.md").read_text()
    assert "| result | paper | model | robots | robots, touch rule |" in text
    assert "| check | paper | value | interval | tolerance | holds |" in text
    # report.md wraps a long headline cell down its column: the first column, read down,
    # holds each result whole.
    down = " ".join(
        line.split(" | ")[0].removeprefix("| ") for line in text.splitlines() if line[:2] == "| "
    )
    assert "median table vs optimal guard, 1 games" in down
    assert "payoff_curve.png" in text and "sim-to-real/gaps.png" in text
    for name in ("robots-optimal", "model-irrational", "touch-optimal", "finetune-optimal"):
        assert (tmp_path / "r" / f"online-{name}" / "summary.json").is_file()
    assert (tmp_path / "r" / "online-comparison.png").stat().st_size > 10_000
    assert (tmp_path / "r" / "learning-curves.png").stat().st_size > 10_000
    assert (tmp_path / "r" / "online-learners.png").stat().st_size > 10_000
    assert report["headline"][15]["result"].startswith("actor-critic online (territory prior)")
    assert (tmp_path / "r" / "train-irrational-improved" / "summary.json").is_file()
    # Beyond the paper: the radius-aware pair, learned guards (on the robots too), both sides.
    assert report["headline"][18]["result"].startswith("sim-to-sim")
    assert "MuJoCo: NE" in report["headline"][18]["robots"]
    beyond = [row["result"] for row in report["headline"][19:]]
    assert beyond[0].startswith("radius-aware pair")
    assert report["headline"][19]["model"].split("; ")[1:] == ["4.452", "3.960"]
    assert beyond[1].startswith("actor-critic guard (improved) vs NE invader, 2 trained tables")
    assert "gap" in report["headline"][20]["robots"]
    assert "exploitability on test: guard" in report["headline"][22]["model"]
    assert "exploitability on arena: guard" in report["headline"][22]["model"]
    assert beyond[4].startswith("regret on 4 contested starts vs optimal / optimal-r")
    assert "; arena: vs ne " in report["headline"][20]["model"]
    assert (tmp_path / "r" / "beyond" / "guard-both" / "invader-01.npz").is_file()
    # Run again: every evaluation is reused, every session reloaded, the report the same.
    again = run_reproduce(tmp_path / "r", budget=tiny, log=lines.append)
    assert again["headline"] == report["headline"]
    assert json.loads((tmp_path / "r" / "report.json").read_text())["budget"]["runs"] == 2
    # Every JSON file of the reproduction is standard JSON (one game: null spreads, not NaN).
    for path in (tmp_path / "r").rglob("*.json"):
        json.loads(path.read_text(), parse_constant=lambda c, p=path: pytest.fail(f"{p}: {c}"))
    assert any(line.startswith("[4/4]") for line in lines)
    # The rerun played no evaluation: 2 guards x 6 setups x (2 tables + the NE invader).
    assert [line for line in lines if "evaluations of" in line][-1].count("36 evaluations") == 1
    assert "(36 stored)" in [line for line in lines if "evaluations of" in line][-1]


@pytest.mark.slow
def test_train_on_the_physics_robots(run_cli, tmp_path, capsys):
    out = tmp_path / "t"
    args = [
        "train",
        "--guard",
        "optimal",
        "--backend",
        "physics",
        "--runs",
        2,
        "--epochs",
        2,
        "--workers",
        2,
        "--out",
        out,
        "--json",
    ]
    code, stdout, err = run_cli(args)
    assert code == 0 and err == ""
    s = json.loads(stdout)
    assert s["backend"] == "physics" and len(s["final_payoffs"]) == 2
    assert sorted(p.parent.name for p in out.rglob("*.npz")) == ["run-00", "run-01"]
    # The centre-distance rule: the NE invader scores on the robots about what it does on the
    # model (3.976); a game, not a mean, so the bound is loose.
    assert 3.9 < s["ne_payoff"] < 4.3
    # One worker gives the same study: every random draw is seeded per simulation.
    code, stdout, _ = run_cli([*args[:-5], "--workers", 1, "--out", tmp_path / "u", "--json"])
    assert json.loads(stdout)["final_payoffs"] == s["final_payoffs"]


def test_evaluation_games_are_the_same_on_any_number_of_processes(qtable):
    from learning.experiments.judge.evaluate import evaluate_table
    from learning.qtable import load_qtable
    from sim.core.config import GameConfig

    table, short = load_qtable(qtable), GameConfig(time_limit=3.0)

    def trajectories(games, workers):
        ev = evaluate_table(table, "optimal", "physics", games, 5, config=short, workers=workers)
        return [r.trajectory.tobytes() for r in ev.records]

    one = trajectories(3, 1)
    assert trajectories(3, 2) == one
    # Each game has its own streams: the first games of a longer evaluation are the same.
    assert trajectories(4, 2)[:3] == one
    assert len(set(one)) == 3  # start jitter and tracker noise differ from game to game


@pytest.mark.parametrize("invader", ["table", "ne"])
def test_a_short_model_evaluation_in_plain_python_plays_the_compiled_games(qtable, invader):
    from learning.experiments.judge.evaluate import PLAIN_GAMES, evaluate_table
    from learning.qtable import load_qtable

    table = load_qtable(qtable) if invader == "table" else invader

    def trajectories(games):
        ev = evaluate_table(table, "irrational", "kinematic", games, 7)
        return [r.trajectory.tobytes() for r in ev.records]

    plain = trajectories(PLAIN_GAMES)  # few games: plain Python
    assert trajectories(PLAIN_GAMES + 1)[:PLAIN_GAMES] == plain  # more: compiled


def test_tracker_filter_options_reach_the_physics_parameters(run_cli, tmp_path):
    from learning.cli import build_parser
    from learning.cli.common import physics_params_from_args

    argv = ["play", "--backend", "physics", "--position-noise", "0.05", "--tracker-filter"]
    argv += ["kalman", "--filter-position-noise", "0.03", "--filter-acceleration", "0.8"]
    args = build_parser().parse_args(argv)
    tracker = physics_params_from_args(args).tracker
    assert (tracker.filter, tracker.position_noise, tracker.filter_position_noise) == (
        "kalman",
        0.05,
        0.03,
    )
    assert tracker.filter_acceleration == 0.8 and tracker.filter_heading_noise is None
    code, _, err = run_cli(["play", "--tracker-filter", "kalman", "--out", tmp_path / "k"])
    assert code == 2 and "--tracker-filter: only with --backend physics" in err
    code, _, err = run_cli(["play", "--backend", "physics", "--filter-acceleration", "-1"])
    assert code == 2 and "--filter-acceleration" in err
    # Without the filter its settings would be ignored: refused, nothing written.
    for flag in ("--filter-acceleration", "--filter-position-noise"):
        argv = ["play", "--backend", "physics", flag, "0.5", "--out", tmp_path / "f"]
        code, _, err = run_cli(argv)
        assert code == 2 and f"{flag}: only with --tracker-filter kalman" in err
        assert len(err.strip().splitlines()) == 1 and not (tmp_path / "f").exists()


def test_one_run_prints_no_spread_and_no_nan(run_cli, tmp_path):
    for extra in ([], ["--teams", "2v2"]):
        code, text, err = run_cli(
            ["train", "--guard", "optimal", "--runs", 1, "--epochs", 2, *extra,
             "--out", tmp_path / f"t{len(extra)}"]
        )  # fmt: skip
        assert code == 0, err
        line = next(x for x in text.splitlines() if "final" in x)
        assert "(1 run)" in line and "nan" not in text.lower(), line
