"""scripts/examples/train_sb3.py without Stable-Baselines3: its evaluation with a stand-in."""

import sys

import numpy as np
import pytest

from learning.cli.common import UsageError
from learning.deep_policy import PredictPolicy
from learning.experiments.judge.league import start_set
from learning.experiments.runs import policy_eval
from learning.train.invader import ne_benchmark
from sim.core.config import GameConfig
from sim.core.policies import FIXED_INVADERS, fixed_invader_heading
from sim.envs.gymnasium import GuardingTerritoryEnv, unit_action

# The stand-in: a pure function of the observation (the poses), as a trained network is.
STAND_IN = {"observation": "state", "action": "continuous", "action_scale": "unit",
            "dtype": "float32"}  # fmt: skip


def state_ne(obs: np.ndarray) -> np.ndarray:
    """The NE invader from a float32 ``state`` observation."""
    p = GameConfig().kernel()
    ix, iy, _, gx, gy, _ = (float(v) for v in obs)
    return unit_action(fixed_invader_heading(FIXED_INVADERS["ne"], ix, iy, gx, gy, p))


def load():
    from scripts.examples import train_sb3

    return train_sb3


def test_the_ne_baseline_scores_the_league_values():
    ne = policy_eval.evaluate_ne(robot_games=0, games=5)
    assert ne["test"]["optimal"] == {"payoff": ne_benchmark("optimal"), "outcome": "captured"}
    assert set(ne["test"]) == {"optimal", "optimal-r", "irrational"} and "robots" not in ne
    for name in policy_eval.JUDGE_SETS:
        judged = ne[name]["guards"]["optimal"]
        assert ne[name]["n_starts"] == 5 and judged["to_best_analytic"]["n"] == 5
        assert judged["to_best_analytic"]["mean"] >= 0  # NE is one of the analytic invaders
        assert judged["to_benchmark"]["mean"] == 0
        assert len(ne[name]["rows"]) == 5 * len(policy_eval.REGRET_GUARDS)


def test_a_stand_in_policy_is_judged_on_the_league_sets():
    policy = PredictPolicy(state_ne, 1, STAND_IN)
    got = policy_eval.evaluate(policy, robot_games=0, games=6)
    ne = policy_eval.evaluate_ne(robot_games=0, games=6)
    # The stand-in sees float32 poses and answers a float32 action: the NE game, rounded.
    assert got["test"]["optimal"]["payoff"] == pytest.approx(ne_benchmark("optimal"), abs=1e-3)
    assert got["test"]["optimal"]["payoff"] != ne["test"]["optimal"]["payoff"]
    for name in policy_eval.JUDGE_SETS:
        mine = got[name]["guards"]["optimal"]
        assert mine["to_benchmark"]["mean"] == pytest.approx(0, abs=1e-3)
        assert mine["mean_payoff"] == pytest.approx(
            ne[name]["guards"]["optimal"]["mean_payoff"], abs=1e-3
        )
    # A policy that runs straight at +x does worse from the same starts.
    straight = policy_eval.evaluate(
        PredictPolicy(lambda obs: np.zeros(1, np.float32), 1, STAND_IN), robot_games=0, games=6
    )
    for name in policy_eval.JUDGE_SETS:
        regret = straight[name]["guards"]["optimal"]["to_best_analytic"]["mean"]
        assert regret > got[name]["guards"]["optimal"]["to_best_analytic"]["mean"] + 0.5


def test_the_judged_starts_are_the_leagues_and_no_training_stream():
    # The arena stream is never the environment's training stream of any seed.
    arena = [s.pair for s in start_set("arena")[:3]]
    env = GuardingTerritoryEnv(start="random")
    for seed in (100, 101, 102):
        env.reset(seed=seed)
        i, g = env.match.obs.truth
        assert all((tuple(i), tuple(g)) != (tuple(a), tuple(b)) for a, b in arena)


def test_robot_games_are_judged_against_the_model_with_their_jitter():
    ne = policy_eval.robots("ne", 1, 100)
    got = policy_eval.robots(PredictPolicy(state_ne, 1, STAND_IN), 1, 100)
    # The same seeded game in a fresh world: the same start jitter and noise; the float32
    # inputs change the payoff only a little.
    assert got["payoffs"] == pytest.approx(ne["payoffs"], abs=0.05)
    assert got["gap"]["mean"] == pytest.approx(got["payoffs"][0] - got["model_payoffs"][0])
    assert ne["model_payoffs"][0] != ne_benchmark("optimal")  # the model had the jitter
    assert abs(got["gap"]["mean"]) < 0.5


def test_the_control_step_counter_adds_up_every_game():
    pytest.importorskip("stable_baselines3")
    env = load().make_env(25, envs=2, region="arena", seed=0)
    env.reset()
    played, ends = 0, 0
    for _ in range(120):
        _, _, done, infos = env.step(np.full((2, 1), 0.5, np.float32))
        for b in np.flatnonzero(done):
            played += infos[b]["steps"]
            ends += 1
    assert ends >= 1 and env.control_steps == played + int(env.batch.steps.sum())


def test_a_missing_extra_is_a_one_line_error_with_the_install(monkeypatch, capsys, tmp_path):
    monkeypatch.setitem(sys.modules, "stable_baselines3", None)
    script = load()  # importable without it
    with pytest.raises(SystemExit) as exit:
        script.main(["--steps", "10", "--out", str(tmp_path / "out")])
    assert exit.value.code == 2 and not (tmp_path / "out").exists()
    assert capsys.readouterr().err.endswith(
        "error: scripts/examples/train_sb3.py needs the optional dependency stable-baselines3: "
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

    def judged(payoff, regret):
        stats = {"mean": regret, "beats_every_analytic": 0.25}
        guards = {
            g: {"mean_payoff": payoff, "to_best_analytic": stats}
            for g in script.policy_eval.REGRET_GUARDS
        }
        return {"n_starts": 124, "guards": guards}

    ev = {
        "test": {g: {"payoff": 4.0, "outcome": "captured"} for g in ("optimal", "optimal-r")},
        "arena": judged(2.5, 0.2),
        "contested": judged(4.5, 0.4),
        "robots": {"mean": 4.1, "gap": {"mean": 0.1}},
    }
    records = [
        {"seed": s, "evaluation": ev, "decisions": 40, "control_steps": 1000 + s, "wall_s": 10.0}
        for s in (100, 101)
    ]
    ne = {**ev, "test": {g: {"payoff": 3.976} for g in ("optimal", "optimal-r")}}
    ne["robots"] = {"mean": 4.0, "gap": {"mean": 0.02}}
    text = "\n".join(script.report(records, ne))
    assert "100   4.000 (captured)" in text and "1,101" in text
    assert "test payoff vs optimal         : 4.000 +- 0.000 (n=2)   (NE invader 3.976)" in text
    assert "contested (124) vs optimal-r: payoff 4.500 +- 0.000 (n=2), regret 0.400" in text
    assert "beats every analytic on 25.0 +- 0.0 (n=2) %" in text


def test_ppo_learns_every_rollout_of_decisions_whatever_the_games(tmp_path):
    pytest.importorskip("stable_baselines3")
    record = load().train_one("ppo", 3, 128, 25, str(tmp_path), envs=4, rollout=64)
    # 128 decisions over 4 games, 64 a rollout (16 per game): two updates, as one game's 64.
    assert record["rollout"] == 64 and record["decisions"] == 128
    assert (tmp_path / "ppo-seed3.zip").is_file()
