"""scripts/train_sb3.py without Stable-Baselines3: its evaluation with a stand-in policy."""

import importlib.util
import sys
from pathlib import Path

import numpy as np
import pytest

from learning.cli.common import UsageError
from learning.experiments import policy_eval
from learning.training import ne_benchmark
from sim.starts import TrainingRegion

SCRIPTS = Path(__file__).resolve().parents[2] / "scripts"
# The stand-in: a pure function of the observation (the poses), as a trained network is.
STAND_IN = {"observation": "state", "action": "continuous", "action_scale": "unit",
            "dtype": "float32", "hold": 1}  # fmt: skip


def load():
    spec = importlib.util.spec_from_file_location("train_sb3", SCRIPTS / "train_sb3.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_the_ne_baseline_scores_the_ne_invaders_payoff():
    ne = policy_eval.evaluate_ne(starts=4, robot_games=0)
    assert ne["test"]["payoff"] == ne_benchmark("optimal")
    assert ne["test"]["outcome"] == "captured" and ne["test"]["decisions"] == 1152
    assert "robots" not in ne and ne["region"]["n"] == 4


def test_a_stand_in_policy_is_evaluated_as_the_toolkits_tables_are():
    def make_predict(_env):
        return policy_eval.state_ne_predict

    got = policy_eval.evaluate(make_predict, STAND_IN, starts=6, start_seed=100, robot_games=0)
    ne = policy_eval.evaluate_ne(starts=6, start_seed=100, robot_games=0)
    # The stand-in sees float32 poses and answers a float32 action: the NE game, rounded.
    assert got["test"]["payoff"] == pytest.approx(ne_benchmark("optimal"), abs=1e-3)
    assert got["test"]["payoff"] != ne["test"]["payoff"]  # it did play through the rounding
    assert got["region"]["payoffs"] == pytest.approx(ne["region"]["payoffs"], abs=1e-3)
    assert got["region"]["mean"] == pytest.approx(np.mean(got["region"]["payoffs"]))
    assert got["region"]["half_width"] > 0 and got["region"]["reached"] >= 1
    # A policy that runs straight at +x does worse from the same starts.
    straight = policy_eval.evaluate(
        lambda env: lambda obs: np.zeros(1, np.float32), STAND_IN, starts=6, robot_games=0
    )
    assert straight["region"]["mean"] > got["region"]["mean"] + 0.5


def test_the_training_region_starts_follow_the_seed():
    a = policy_eval.training_starts(3, 100)
    assert a == policy_eval.training_starts(3, 100) and a != policy_eval.training_starts(3, 101)
    rng = np.random.default_rng(100)
    i, g = TrainingRegion().draw(rng)
    assert a[0] == {"invader_start": (i.x, i.y, 0.0), "guard_start": (g.x, g.y, 0.0)}


def test_held_decisions_are_evaluated_with_their_hold():
    held = policy_eval.evaluate(
        lambda env: policy_eval.state_ne_predict, {**STAND_IN, "hold": 25}, starts=2,
        robot_games=0,
    )  # fmt: skip
    assert held["test"]["decisions"] == -(-held["test"]["steps"] // 25)
    assert abs(held["test"]["payoff"] - ne_benchmark("optimal")) < 0.5


def test_robot_games_pair_the_policy_with_the_ne_invader():
    ne = policy_eval.evaluate_ne(starts=1, robot_games=1, robot_seed=100)
    got = policy_eval.evaluate(
        lambda env: policy_eval.ne_predict(env), {"action": "continuous"}, starts=1,
        robot_games=1, robot_seed=100,
    )  # fmt: skip
    # The same seeded game in a fresh world: the very same payoff.
    assert got["robots"]["payoffs"] == ne["robots"]["payoffs"]
    assert got["robots"]["gap"] == pytest.approx(got["robots"]["mean"] - got["test"]["payoff"])
    assert abs(got["robots"]["gap"]) < 0.5


def test_the_control_step_counter_adds_up_every_game():
    script = load()
    counter = script.ControlSteps()
    env = script.make_env(25, counter)
    env.reset(seed=0)
    played, ends = 0, 0
    for _ in range(120):
        _, _, terminated, truncated, info = env.step(np.array([0.5], np.float32))
        if terminated or truncated:
            played += info["steps"]
            ends += 1
            env.reset()
    assert ends >= 1 and counter.total == played + env.unwrapped.match.steps


def test_a_missing_extra_is_a_one_line_error_with_the_install(monkeypatch, capsys, tmp_path):
    monkeypatch.setitem(sys.modules, "stable_baselines3", None)
    script = load()  # importable without it
    with pytest.raises(SystemExit) as exit:
        script.main(["--steps", "10", "--out", str(tmp_path / "out")])
    assert exit.value.code == 2 and not (tmp_path / "out").exists()
    assert capsys.readouterr().err.endswith(
        "error: scripts/train_sb3.py needs the optional dependency stable-baselines3: "
        "pip install .[deep]\n"
    )
    with pytest.raises(UsageError, match=r"pip install \.\[deep\]$"):
        script.require_sb3()


@pytest.mark.parametrize("option", ["--robot-games=-1", "--hold=0", "--steps=0", "--algo=dqn"])
def test_bad_values_are_refused(option, capsys):
    with pytest.raises(SystemExit) as exit:
        load().main([option])
    err = capsys.readouterr().err
    assert exit.value.code == 2 and err.count("\n") == 1 and option.split("=")[0] in err


def test_the_report_prints_per_seed_and_mean_lines():
    script = load()
    ev = {
        "test": {"payoff": 4.0, "outcome": "captured"},
        "region": {"mean": 2.5, "reached": 10},
        "robots": {"mean": 4.1, "gap": 0.1},
    }
    records = [
        {"seed": s, "evaluation": ev, "decisions": 40, "control_steps": 1000 + s, "wall_s": 10.0}
        for s in (100, 101)
    ]
    ne = {"test": {"payoff": 3.976}, "region": {"mean": 2.4}, "robots": {"mean": 4.0, "gap": 0.02}}
    text = "\n".join(script.report(records, ne))
    assert "100   4.000 (captured)" in text and "1,101" in text
    assert "test payoff vs optimal : 4.000 +- 0.000 (n=2)   (NE invader 3.976)" in text
    assert "ratio 1.042" in text
