"""Every JSON file and ``--json`` record parses under a strict parser: no NaN, no Infinity.

Other tools read them (``JSON.parse`` rejects ``NaN``); an undefined value is ``null``.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from sim.util.atomic import json_ready, json_text, write_json


def strict(text: str):
    """``json.loads`` that refuses NaN, Infinity and -Infinity."""

    def refuse(constant: str):
        raise ValueError(f"not standard JSON: {constant}")

    return json.loads(text, parse_constant=refuse)


def test_non_finite_numbers_become_null(tmp_path):
    obj = {"std": float("nan"), "rate": np.float64("inf"), "n": np.int64(3), "a": np.array([1.0])}
    assert json_ready(obj) == {"std": None, "rate": None, "n": 3, "a": [1.0]}
    write_json(tmp_path / "x.json", {"v": [1.0, math.nan, (2, -math.inf)]})
    assert strict((tmp_path / "x.json").read_text()) == {"v": [1.0, None, [2, None]]}
    with pytest.raises(ValueError, match="NaN"):
        strict(json.dumps({"x": math.nan}))  # the check itself can fail
    assert strict(json_text({"x": math.nan})) == {"x": None}


COMMANDS = [
    ["play", "--json", "--no-plot"],
    ["train", "--guard", "optimal", "--runs", 1, "--epochs", 2, "--json"],
    ["evaluate", "--invader", "ne", "--guard", "optimal", "--games", 1, "--json"],
    ["evaluate", "--invader", "ne", "--guard", "optimal", "--starts", "contested", "--games", 3,
     "--json"],
    ["league", "--starts", "test", "--json"],
    ["online", "--guard", "optimal", "--backend", "kinematic", "--games", 1, "--json"],
    ["train", "--learn", "both", "--learner", "facl", "--runs", 1, "--epochs", 2, "--br-seeds", 1,
     "--judge-starts", "test", "--json"],
]  # fmt: skip


@pytest.mark.parametrize("args", COMMANDS, ids=lambda a: " ".join(map(str, a[:3])))
def test_every_json_record_and_file_is_standard(run_cli, tmp_path, args):
    # One game, one run: the spreads are undefined (null), never NaN.
    code, text, err = run_cli([*args, "--out", tmp_path / "o"])
    assert code == 0, err
    strict(text)
    files = list(Path(tmp_path / "o").rglob("*.json"))
    assert files
    for path in files:
        strict(path.read_text())
