"""``territory play``: JSON output, files, and bad input."""

import csv
import json
import subprocess
import sys

import pytest

from learning.cli import main


def test_play_json_and_files(tmp_path, capsys):
    out = tmp_path / "play"
    assert main(["play", "--out", str(out), "--json"]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert {"payoff", "outcome", "steps", "duration_s"} <= summary.keys()
    assert summary["outcome"] == "captured"
    assert summary["payoff"] == pytest.approx(3.9762474329310216)
    assert summary["duration_s"] == pytest.approx(summary["steps"] * 0.01)
    rows = list(csv.DictReader(open(out / "game.csv")))
    assert len(rows) == summary["steps"] + 1
    assert float(rows[0]["invader_x"]) == 5.0 and float(rows[0]["guard_y"]) == 25.0
    assert (out / "trajectory.png").stat().st_size > 10_000
    assert json.loads((out / "summary.json").read_text())["payoff"] == summary["payoff"]


def test_play_without_a_plot_loads_neither_numba_nor_matplotlib(tmp_path):
    """One game is played in plain Python: the heavy imports are for commands that need them."""
    out = tmp_path / "play"
    code = (
        "import sys; from learning.cli import main; "
        f"assert main(['play', '--out', {str(out)!r}, '--no-plot', '--json']) == 0; "
        "print(sorted(m for m in ('numba', 'matplotlib', 'scipy', 'pybullet') if m in sys.modules))"
    )
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert done.stdout.strip().splitlines()[-1] == "[]"
    summary = json.loads((out / "summary.json").read_text())
    assert summary["payoff"] == pytest.approx(3.9762474329310216)
    assert "plot" not in summary["files"] and not (out / "trajectory.png").exists()


def test_play_options(tmp_path, capsys):
    args = [
        "play",
        "--invader",
        "straight",
        "--guard",
        "irrational",
        "--invader-start",
        "7,7",
        "--guard-start",
        "2,28",
        "--invader-heading",
        "0.5",
        "--out",
        str(tmp_path),
        "--json",
    ]
    assert main(args) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["invader_start"] == [7.0, 7.0, 0.5]
    assert summary["outcome"] == "reached"


@pytest.mark.parametrize("guard_start", ["20,15", "20,16.9", "22,15"])
def test_the_guard_may_start_on_or_inside_the_territory(tmp_path, capsys, guard_start):
    # It guards it: only the invader must start outside.
    out = tmp_path / "play"
    args = ["play", "--guard-start", guard_start, "--out", str(out), "--json"]
    assert main(args) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["guard_start"][:2] == [float(v) for v in guard_start.split(",")]
    assert summary["outcome"] in ("captured", "timeout")


BAD = [
    (["--invader-start", "31,5"], "--invader-start", "outside the arena"),
    (["--guard-start", "5,-1"], "--guard-start", "outside the arena"),
    (["--invader-start", "19,15"], "--invader-start", "inside the territory"),
    (["--invader-start", "20,15", "--guard-start", "5,25"], "--invader-start", "territory"),
    (["--guard-start", "6,6"], "--guard-start", "capture distance"),
    (["--invader-start", "nan,5"], "--invader-start", "finite"),
    (["--invader-start", "5"], "--invader-start", "X,Y"),
    (["--guard-heading", "inf"], "--guard-heading", "finite"),
    (["--invader", "smart"], "--invader", "invalid choice"),
    (["--guard", "lazy"], "--guard", "invalid choice"),
]


@pytest.mark.parametrize("extra, name, phrase", BAD)
def test_bad_input_is_one_line_exit_2_nothing_written(tmp_path, capsys, extra, name, phrase):
    out = tmp_path / "out"
    with pytest.raises(SystemExit) as exc:
        code = main(["play", "--out", str(out), *extra])
        raise SystemExit(code)
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and name in err and phrase in err
    assert "Traceback" not in err
    assert not out.exists()


def test_console_script_bad_input_has_no_traceback(tmp_path):
    proc = subprocess.run(
        [
            sys.executable,
            "-m",
            "learning.cli",
            "play",
            "--invader-start",
            "40,40",
            "--out",
            str(tmp_path / "x"),
        ],
        capture_output=True,
        text=True,
        check=False,
    )
    assert proc.returncode == 2
    assert proc.stdout == ""
    assert proc.stderr.strip().startswith("territory play: error: --invader-start")
    assert len(proc.stderr.strip().splitlines()) == 1


def test_play_teams_json_files_and_figure(tmp_path, capsys):
    from sim.team.game import play_team_game
    from sim.team.rules import TeamConfig

    out = tmp_path / "team"
    args = ["play", "--teams", "2v3", "--guard", "irrational", "--out", str(out), "--json"]
    assert main([*args, "--invader-start", "5,5", "--invader-start", "9,5,1.5"]) == 0
    summary = json.loads(capsys.readouterr().out)
    team = TeamConfig("2v3", [(5, 5), (9, 5, 1.5)])
    rec = play_team_game(team, "ne", "irrational")
    assert summary["payoff"] == rec.team_payoff and summary["reached"] == rec.reached
    assert summary["invaders"] == [
        {"outcome": o, "payoff": v, "steps": n}
        for o, v, n in zip(rec.outcomes, rec.payoffs, rec.invader_steps, strict=True)
    ]
    assert summary["invader_starts"] == [[5.0, 5.0, 0.0], [9.0, 5.0, 1.5]]
    assert summary["guard_starts"][2] == [15.0, 25.0, 0.0] and summary["teams"] == "2v3"
    assert "not a proven equilibrium" in summary["note"]
    rows = list(csv.DictReader(open(out / "game.csv")))
    assert len(rows) == rec.steps + 1 and float(rows[0]["guard2_x"]) == 15.0
    assert float(rows[-1]["invader1_x"]) == rec.trajectory[-1, 3]
    assert (out / "trajectory.png").stat().st_size > 10_000


def test_play_teams_on_the_physics_robots(tmp_path, capsys):
    import numpy as np

    from sim.core.config import GameConfig
    from sim.physics import PhysicsParams
    from sim.registry import make_team_backend
    from sim.team.game import play_team_game
    from sim.team.rules import TeamConfig

    # Short starts (about 400 steps): invader 0 is captured first, invader 1 plays on.
    starts = ["--invader-start", "10,10", "--invader-start", "14,8"]
    starts += ["--guard-start", "10,15", "--guard-start", "17,10"]
    out = tmp_path / "robots"
    args = ["play", "--teams", "2v2", "--backend", "physics", "--seed", "4", "--out", str(out)]
    assert main([*args, *starts, "--json"]) == 0
    summary = json.loads(capsys.readouterr().out)
    team = TeamConfig("2v2", [(10, 10), (14, 8)], [(10, 15), (17, 10)])
    world = np.random.Generator(np.random.PCG64(np.random.SeedSequence(4).spawn(2)[1]))
    with make_team_backend("physics", GameConfig(), "2v2", rng=world, params=PhysicsParams()) as b:
        rec = play_team_game(team, "ne", "optimal", backend=b)
    assert summary["backend"] == "physics" and summary["payoff"] == rec.team_payoff
    assert summary["invaders"] == [
        {"outcome": o, "payoff": v, "steps": n}
        for o, v, n in zip(rec.outcomes, rec.payoffs, rec.invader_steps, strict=True)
    ]
    assert rec.invader_steps[0] != rec.invader_steps[1]
    kinematic = play_team_game(team, "ne", "optimal")
    assert rec.trajectory.tobytes() != kinematic.trajectory.tobytes()  # the robots, not the model
    rows = list(csv.DictReader(open(out / "game.csv")))
    assert len(rows) == rec.steps + 1 and float(rows[-1]["guard1_y"]) == rec.trajectory[-1, 10]
    assert (out / "trajectory.png").stat().st_size > 10_000


@pytest.mark.physics  # the GIF is drawn by PyBullet's renderer
def test_play_teams_records_a_gif_of_every_player(tmp_path, capsys):
    from PIL import Image

    gif = tmp_path / "team.gif"
    # Each invader drives straight at a guard facing it: both captured after about 0.5 s.
    starts = ["--invader-start", "14,15", "--invader-start", "26,15,3.1416"]
    starts += ["--guard-start", "17.5,15,3.1416", "--guard-start", "22.5,15"]
    starts += ["--guard-start", "3,3"]
    args = ["play", "--teams", "2v3", "--out", str(tmp_path / "t"), "--record", str(gif)]
    args += ["--invader", "straight", "--guard", "irrational"]
    assert main([*args, *starts, "--json"]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["files"]["animation"] == str(gif)
    with Image.open(gif) as image:
        assert image.n_frames == summary["steps"] // 10 + 1 + (summary["steps"] % 10 > 0)


def test_play_teams_text(tmp_path, capsys):
    assert main(["play", "--teams", "3v2", "--out", str(tmp_path / "t")]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[0].startswith("3v2 after ") and "/ 3 reached" in lines[0]
    assert [line.split(":")[0] for line in lines[1:4]] == [f"  invader {k}" for k in range(3)]


def test_explicit_1v1_is_todays_game(tmp_path, capsys):
    assert main(["play", "--out", str(tmp_path / "a"), "--json"]) == 0
    default = json.loads(capsys.readouterr().out)
    assert main(["play", "--teams", "1v1", "--out", str(tmp_path / "b"), "--json"]) == 0
    explicit = json.loads(capsys.readouterr().out)
    assert "invaders" not in default and "reached" not in default
    for s in (default, explicit):
        del s["files"]
    assert explicit == default
    assert main(["play", "--invader-start", "7,7,0.5", "--out", str(tmp_path / "c"), "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["invader_start"] == [7.0, 7.0, 0.5]


TEAM_BAD = [
    (["--teams", "0v2"], "--teams: must be NvM with 1 <= N, M <= 8, got '0v2'"),
    (["--teams", "9v1"], "--teams: must be NvM with 1 <= N, M <= 8, got '9v1'"),
    (["--teams", "2x2"], "--teams: must be NvM with 1 <= N, M <= 8, got '2x2'"),
    (["--teams", "2v2", "--robot-contact", "capture"], "--robot-contact: only with --backend"),
    (
        ["--teams", "2v2", "--backend", "physics", "--invader", "fql"],
        "--invader: --teams 2v2 takes one of ne, straight",
    ),
    (
        ["--teams", "2v2", "--backend", "physics", "--invader-start", "5,5"],
        "--invader-start: needs 2 starts",
    ),
    (
        ["--teams", "2v2", "--backend", "physics", "--guard-start", "5,5", "--guard-start", "9,9"],
        "--invader-start[0]: starts 0 from --guard-start[0], within the capture distance",
    ),
    (["--teams", "2v2", "--backend", "physics", "--record", "a.mp4"], "--record: expected a .gif"),
    (["--teams", "2v2", "--invader", "fql"], "--invader: --teams 2v2 takes one of ne, straight"),
    (["--teams", "2v2", "--invader-start", "5,5"], "--invader-start: needs 2 starts"),
    (["--teams", "1v2", "--guard-start", "5,25"], "--guard-start: needs 2 starts"),
    (
        ["--teams", "2v2", "--invader-start", "5,5", "--invader-start", "10,24"],
        "--invader-start[1]: starts 1 from --guard-start[1], within the capture distance",
    ),
    (["--teams", "2v1", "--guard-start", "40,3"], "--guard-start[0]: (40, 3) is outside"),
    (["--teams", "1v2", "--invader-start", "20,16"], "--invader-start[0]: (20, 16) is inside"),
    (["--teams", "2v2", "--invader-heading", "1"], "--invader-heading: only with 1v1"),
    (["--teams", "2v2", "--record", "x.png"], "--record: expected a .gif file name, got 'x.png'"),
    (["--invader-start", "5,5", "--invader-start", "6,6"], "--invader-start: given 2 times"),
    (["--guard-start", "5,25,1", "--guard-heading", "2"], "--guard-heading: the start"),
    (["--teams", "2v2", "--invader-start", "5"], "--invader-start: expected X,Y or X,Y,PHI"),
]


@pytest.mark.parametrize("extra, phrase", TEAM_BAD)
def test_bad_team_input_is_one_line_exit_2_nothing_written(tmp_path, capsys, extra, phrase):
    out = tmp_path / "out"
    with pytest.raises(SystemExit) as exc:
        raise SystemExit(main(["play", "--out", str(out), *extra]))
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and phrase in err and "Traceback" not in err
    assert not out.exists()


def test_a_team_game_without_a_plot_writes_no_figure(tmp_path, capsys):
    out = tmp_path / "team"
    assert main(["play", "--teams", "2v2", "--out", str(out), "--no-plot", "--json"]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert "plot" not in summary["files"] and not (out / "trajectory.png").exists()
    assert (out / "game.csv").is_file() and summary["reached"] == 0
