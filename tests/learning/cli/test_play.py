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
