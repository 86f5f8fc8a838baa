"""``teams`` in study files: a key, an axis, and the team cells' games."""

import csv

import pytest

from learning.cli import main
from learning.experiments.study.spec import parse_study
from sim.util.validate import ConfigError

TEAMS = """\
name = "teams"
seed = 2
train = { epochs = 3 }

[base]
backend = "kinematic"
teams = "2v2"

[measure]
frozen = { games = 2 }
online = { games = 2 }

[axes]
teams = ["1v1", "2v1"]
"""


def test_teams_is_a_key_and_an_axis():
    base = {"backend": "kinematic", "teams": "2v2"}
    spec = parse_study({"base": base, "measure": {"online": {"games": 1}},
                        "axes": {"teams": ["1v1", "3v2"]}})  # fmt: skip
    assert [c.params["teams"] for c in spec.cells] == ["1v1", "3v2"]
    spec = parse_study({"base": base, "measure": {"online": {"games": 1}}})
    assert [c.params["teams"] for c in spec.cells] == ["2v2"]


@pytest.mark.parametrize(
    ("base", "phrase"),
    [
        ({"backend": "kinematic", "teams": "2x2"}, "teams"),
        ({"backend": "kinematic", "teams": "9v1"}, "teams"),
        ({"backend": "kinematic", "teams": "2v2", "guard": "sleepy"}, "guard"),
        ({"backend": "physics", "teams": "2v2"}, "kinematic"),
    ],
)
def test_bad_team_cells_are_refused(base, phrase):
    with pytest.raises(ConfigError, match=phrase):
        parse_study({"base": base, "measure": {"online": {"games": 1}}})


def test_the_radius_aware_guard_team_is_a_team_cell():
    base = {"backend": "kinematic", "teams": "2v2"}
    spec = parse_study({"base": base, "measure": {"online": {"games": 1}},
                        "axes": {"guard": ["optimal", "optimal-r"]}})  # fmt: skip
    assert [c.params["guard"] for c in spec.cells] == ["optimal", "optimal-r"]


def test_a_team_study_runs(tmp_path):
    path = tmp_path / "teams.toml"
    path.write_text(TEAMS)
    assert main(["study", str(path), "--out", str(tmp_path / "out"), "--workers", "1"]) == 0
    with open(tmp_path / "out" / "results.csv", newline="") as fh:
        table = list(csv.DictReader(fh))
    assert len(table) == 2 * (2 + 2)
    by_teams = {r["teams"]: r for r in table}
    assert set(by_teams) == {"1v1", "2v1"}
    # A team game's outcome is every invader's; a 1v1 game's is the one.
    assert len(by_teams["2v1"]["outcome"].split()) == 2
    assert len(by_teams["1v1"]["outcome"].split()) == 1
