"""scripts/examples/train_mappo.py: its judging with a stand-in, and one tiny MAPPO run."""

from __future__ import annotations

import json

import numpy as np
import pytest

from scripts.examples import train_mappo


def heads_for_t(obs: np.ndarray) -> np.ndarray:
    theta = obs[..., 0].astype(np.float64)
    return (np.where(theta > np.pi, theta - 2 * np.pi, theta) / np.pi).astype(np.float32)


def test_judging_a_stand_in_gives_every_set_and_opponent():
    figures = train_mappo.judge(heads_for_t, "invader", hold=1, games=4)
    assert list(figures) == ["test", "arena", "contested"] and figures["test"]["starts"] == 1
    optimal = figures["arena"]["opponents"]["optimal"]
    assert len(optimal["payoffs"]) == 4 and optimal["regret"]["mean"] >= 0.0
    records = [{"seed": s, "wall_s": 1.0, "cpu_s": 1.0, "evaluation": figures} for s in (1, 2)]
    lines = train_mappo.report(records, "invader")
    assert any("arena (4) vs optimal" in line and "pairwise-NE invaders" in line for line in lines)


def test_a_tiny_mappo_run_trains_judges_and_writes(tmp_path, capsys):
    pytest.importorskip("benchmarl")
    out = tmp_path / "mappo"
    train_mappo.main(["--task", "guards", "--seeds", "5", "--frames", "600", "--envs", "12",
                      "--epochs", "1", "--games", "2", "--out", str(out)])  # fmt: skip
    record = json.loads((out / "mappo-guards-seed5.json").read_text())
    assert record["frames"] == 600 and record["wall_s"] > 0
    assert set(record["evaluation"]["arena"]["opponents"]) == {"ne", "ne-r", "straight"}
    assert (out / "mappo-guards-seed5.pt").stat().st_size > 0
    assert "regret" in capsys.readouterr().out
