"""Q-table files: round trip and refusal of anything that does not fit."""

import json

import numpy as np
import pytest

from learning.fuzzy import RuleBase, default_rule_base
from learning.qtable import QTable, QTableError, load_qtable, save_qtable


def table():
    q = np.random.default_rng(0).normal(size=(225, 8))
    return QTable(q, default_rule_base(), "circular", {"seed": 3, "epochs": 400})


def test_round_trip(tmp_path):
    path = tmp_path / "q.npz"
    save_qtable(path, table())
    back = load_qtable(path)
    assert np.array_equal(back.q, table().q)
    assert back.defuzz == "circular"
    assert back.meta == {"seed": 3, "epochs": 400}
    assert np.array_equal(back.rule_base.actions, default_rule_base().actions)
    assert [p.name for p in tmp_path.iterdir()] == ["q.npz"]  # no temp file left behind


def write(path, **arrays):
    base = {
        "q": np.zeros((225, 8)),
        "theta_centres": default_rule_base().theta_centres,
        "d_centres": default_rule_base().d_centres,
        "actions": default_rule_base().actions,
        "meta": np.array(json.dumps({"schema_version": 1, "defuzz": "arithmetic"})),
    }
    base.update(arrays)
    base = {k: v for k, v in base.items() if v is not None}
    np.savez(path, **base)
    return path


@pytest.mark.parametrize(
    "arrays, phrase",
    [
        ({"q": np.zeros((225, 7))}, "shape"),
        ({"q": np.zeros((224, 8))}, "shape"),
        ({"q": np.zeros((225, 8), dtype=np.float32)}, "float32"),
        ({"q": np.full((225, 8), np.nan)}, "non-finite"),
        ({"q": None}, "missing q"),
        ({"meta": None}, "missing meta"),
        (
            {"meta": np.array(json.dumps({"schema_version": 9, "defuzz": "arithmetic"}))},
            "schema_version",
        ),
        ({"meta": np.array(json.dumps({"schema_version": 1, "defuzz": "mode"}))}, "defuzz"),
        ({"meta": np.array("{not json")}, "JSON"),
        ({"d_centres": np.array([0.0, -10.0, 10.0])}, "increasing"),
    ],
)
def test_bad_files_are_refused(tmp_path, arrays, phrase):
    path = write(tmp_path / "bad.npz", **arrays)
    with pytest.raises(QTableError, match=phrase) as err:
        load_qtable(path)
    assert str(path) in str(err.value)


def test_truncated_and_missing_files(tmp_path):
    path = tmp_path / "q.npz"
    save_qtable(path, table())
    data = path.read_bytes()
    path.write_bytes(data[: len(data) // 2])
    with pytest.raises(QTableError, match="unreadable"):
        load_qtable(path)
    with pytest.raises(QTableError, match="no such file"):
        load_qtable(tmp_path / "none.npz")


def test_a_table_that_does_not_fit_its_rule_base():
    rb = default_rule_base()
    small = RuleBase(rb.theta_centres[:5], rb.d_centres, rb.actions)
    with pytest.raises(QTableError, match="shape"):
        QTable(np.zeros((225, 8)), small)
