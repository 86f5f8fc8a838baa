"""A network's decisions held for ``hold`` periods play the same game as the environment."""

import json

import numpy as np
import pytest

from learning.deep_policy import DeepPolicy, PredictPolicy, load_deep_policy
from learning.experiments.judge.league import (
    Entrant,
    analytic,
    parse_entrants,
    play_league,
    start_set,
)
from sim.core.config import GameConfig
from sim.core.policies import FIXED_INVADERS, fixed_invader_heading
from sim.envs.gymnasium import GuardingTerritoryEnv, unit_action
from sim.util.validate import ConfigError

STATE = {"observation": "state", "action": "continuous", "action_scale": "unit",
         "dtype": "float32"}  # fmt: skip


def state_ne(obs: np.ndarray) -> np.ndarray:
    """The NE invader from a float32 ``state`` observation: a pure function, as a network is."""
    p = GameConfig().kernel()
    ix, iy, _, gx, gy, _ = (float(v) for v in obs)
    return unit_action(fixed_invader_heading(FIXED_INVADERS["ne"], ix, iy, gx, gy, p))


def env_payoff(predict, options, hold, start, guard="optimal") -> float:
    env = GuardingTerritoryEnv(guard=guard, hold=hold, **options)
    i0, g0 = start.pair
    obs, _ = env.reset(options={"invader_start": tuple(i0), "guard_start": tuple(g0)})
    while True:
        obs, _, terminated, truncated, info = env.step(predict(obs))
        if terminated or truncated:
            return info["payoff"]


@pytest.mark.parametrize("hold", [1, 25])
def test_a_held_policy_plays_the_environments_game(hold):
    starts = start_set("arena")[:4]
    policy = PredictPolicy(state_ne, hold, STATE)
    league = play_league(
        [*analytic("invader"), Entrant("net", "invader", None, policy)],
        [Entrant("optimal", "guard", "optimal")],
        starts,
        "arena",
    )
    got = league.payoffs[league.index("invader", "net"), 0]
    want = [env_payoff(state_ne, STATE, hold, s) for s in starts]
    assert got.tolist() == want
    # Through float32 and at hold 1 it is the NE invader, to the rounding of its inputs.
    ne = league.payoffs[league.index("invader", "ne"), 0]
    if hold == 1:
        assert np.allclose(got, ne, atol=1e-3)
    else:
        assert not np.allclose(got, ne, atol=1e-3)


def test_a_saved_policy_needs_its_record(tmp_path):
    path = tmp_path / "ppo-seed1.zip"
    path.write_bytes(b"not read")
    with pytest.raises(ConfigError, match=r"^--invaders: .*needs its record ppo-seed1\.json"):
        load_deep_policy(path, "--invaders")
    path.with_suffix(".json").write_text(json.dumps({"algo": "dqn", "hold": 25}))
    with pytest.raises(ConfigError, match="algo must be one of ppo, sac"):
        load_deep_policy(path, "--invaders")
    path.with_suffix(".json").write_text(json.dumps({"algo": "ppo", "hold": 0}))
    with pytest.raises(ConfigError, match="hold must be an integer >= 1"):
        load_deep_policy(path, "--invaders")
    with pytest.raises(ConfigError, match="no such policy file"):
        load_deep_policy(tmp_path / "missing.zip")


def test_an_untrained_sb3_policy_plays_in_the_league_as_in_the_environment(tmp_path):
    sb3 = pytest.importorskip("stable_baselines3")
    from learning.deep_policy import DEEP_ENV

    env = GuardingTerritoryEnv(start="random", hold=25, **DEEP_ENV)
    model = sb3.PPO("MlpPolicy", env, seed=3, device="cpu")
    path = tmp_path / "ppo-seed3.zip"
    model.save(path)
    path.with_suffix(".json").write_text(json.dumps({"algo": "ppo", "hold": 25}))
    (entrant,) = parse_entrants(f"ne,{path}", "invader")[3:]
    assert isinstance(entrant.table, DeepPolicy) and entrant.learner == "ppo"
    starts = start_set("arena")[:3]
    league = play_league(
        [*analytic("invader"), entrant], [Entrant("optimal", "guard", "optimal")], starts, "arena"
    )

    def predict(obs):
        return model.predict(obs, deterministic=True)[0]

    want = [env_payoff(predict, DEEP_ENV, 25, s) for s in starts]
    assert league.payoffs[3, 0].tolist() == want


def test_a_saved_network_is_a_league_entrant_whose_rows_replay_through_play(run_cli, tmp_path):
    sb3 = pytest.importorskip("stable_baselines3")
    from learning.deep_policy import DEEP_ENV

    env = GuardingTerritoryEnv(start="random", hold=10, **DEEP_ENV)
    path = tmp_path / "ppo-seed4.zip"
    sb3.PPO("MlpPolicy", env, seed=4, device="cpu").save(path)
    path.with_suffix(".json").write_text(json.dumps({"algo": "ppo", "hold": 10}))
    code, _, err = run_cli(
        ["league", "--invaders", str(path), "--guards", "optimal", "--starts", "test",
         "--out", tmp_path / "l"]
    )  # fmt: skip
    assert code == 0, err
    rows = (tmp_path / "l" / "league.csv").read_text().splitlines()
    header = rows[0].split(",")
    every = [dict(zip(header, r.split(","), strict=True)) for r in rows[1:]]
    (row,) = [r for r in every if r["invader"] == str(path) and r["guard"] == "optimal"]
    code, text, err = run_cli(
        ["play", "--invader", "fql", "--qtable", path, "--guard", "optimal", "--no-plot",
         "--out", tmp_path / "p", "--json"]
    )  # fmt: skip
    assert code == 0, err
    assert json.loads(text)["payoff"] == pytest.approx(float(row["payoff"]), abs=1e-9)


def test_a_network_among_the_guards_or_in_a_team_league_is_refused(run_cli, tmp_path):
    path = tmp_path / "ppo-seed5.zip"
    path.write_bytes(b"")
    path.with_suffix(".json").write_text(json.dumps({"algo": "ppo", "hold": 10}))
    code, _, err = run_cli(["league", "--guards", str(path), "--out", tmp_path / "g"])
    assert code == 2 and err.count("\n") == 1 and "--guards: unknown policy" in err
    code, _, err = run_cli(
        ["league", "--teams", "2v1", "--invaders", str(path), "--out", tmp_path / "t"]
    )
    assert code == 2 and err.count("\n") == 1
    assert err.startswith("territory league: error: --invaders") and "1v1 only" in err
