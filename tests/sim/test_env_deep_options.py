"""The options deep RL libraries expect: unit actions, float32 observations, held decisions."""

import math
import warnings

import numpy as np
import pytest
from gymnasium import spaces
from gymnasium.utils.env_checker import check_env
from pettingzoo.test import parallel_api_test

from learning.train.invader import ne_benchmark
from sim.core.policies import INVADER_NE, fixed_invader_heading
from sim.envs.gymnasium import GuardingTerritoryEnv, heading_of, unit_action
from sim.envs.pettingzoo import GuardingTerritoryParallelEnv
from sim.util.validate import ConfigError

DEEP = {"action": "continuous", "action_scale": "unit", "dtype": "float32"}


def rollout(env, actions, seed=3, start="random"):
    obs, _ = env.reset(seed=seed, options={"start": start})
    out = [obs]
    for a in actions:
        obs, r, terminated, truncated, info = env.step(a)
        out.append((obs, r, terminated, truncated, info))
        if terminated or truncated:
            break
    return out


@pytest.mark.parametrize("observation", ["fuzzy", "state"])
def test_the_deep_spaces_are_float32_and_unit(observation):
    env = GuardingTerritoryEnv(observation=observation, **DEEP)
    assert env.action_space == spaces.Box(-1.0, 1.0, (1,), np.float32)
    assert env.observation_space.dtype == np.float32
    wide = GuardingTerritoryEnv(observation=observation).observation_space
    assert np.array_equal(env.observation_space.low, wide.low.astype(np.float32))
    assert np.array_equal(env.observation_space.high, wide.high.astype(np.float32))
    obs, _ = env.reset(seed=1, options={"start": "random"})
    for _ in range(200):
        assert obs.dtype == np.float32 and obs in env.observation_space
        obs, *_ = env.step(env.action_space.sample())


def test_float32_observations_are_the_float64_ones_rounded():
    wide = GuardingTerritoryEnv(observation="state", action="continuous")
    narrow = GuardingTerritoryEnv(observation="state", action="continuous", dtype="float32")
    actions = [np.array([0.3 * k]) for k in range(50)]
    for a, b in zip(rollout(wide, actions)[1:], rollout(narrow, actions)[1:], strict=True):
        assert np.array_equal(a[0].astype(np.float32), b[0]) and a[1:] == b[1:]


def test_the_unit_action_stands_for_pi_a():
    assert heading_of("continuous", np.float32(0.5), "unit") == math.pi / 2
    assert heading_of("continuous", [-1.0], "unit") == -math.pi
    assert heading_of("continuous", [0.25], "unit") == math.pi / 4
    assert float(unit_action(math.pi / 2)[0]) == 0.5 and unit_action(0.0).dtype == np.float32
    assert float(unit_action(3 * math.pi / 2)[0]) == pytest.approx(-0.5)  # wrapped first
    with pytest.raises(ValueError, match=r"action: must be one finite value in \[-1, 1\]"):
        heading_of("continuous", [math.nan], "unit")
    # Actions exactly representable in float32: the same games to the bit as the headings.
    units = [np.array([u], dtype=np.float32) for u in (0.25, -0.75, 0.5, 1.0, -0.125)] * 40
    heads = [np.array([math.pi * float(u[0])]) for u in units]
    a = rollout(GuardingTerritoryEnv(action="continuous", action_scale="unit"), units)
    b = rollout(GuardingTerritoryEnv(action="continuous"), heads)
    assert len(a) == len(b) > 100
    for x, y in zip(a[1:], b[1:], strict=True):
        assert np.array_equal(x[0], y[0]) and x[1:] == y[1:]


@pytest.mark.parametrize("hold", [2, 25])
def test_hold_sums_the_rewards_of_k_control_periods(hold):
    held = GuardingTerritoryEnv(action="continuous", observation="state", hold=hold)
    single = GuardingTerritoryEnv(action="continuous", observation="state")
    held.reset(seed=5, options={"start": "random"})
    single.reset(seed=5, options={"start": "random"})
    decisions = 0
    while True:
        a = np.array([0.7 - 0.05 * decisions])
        obs, r, terminated, truncated, info = held.step(a)
        decisions += 1
        total, periods = None, 0
        while periods < hold:
            obs1, r1, term1, trunc1, info1 = single.step(a)
            total = r1 if total is None else total + r1
            periods += 1
            if term1 or trunc1:
                break
        assert np.array_equal(obs, obs1) and r == total
        assert (terminated, truncated, info) == (term1, trunc1, info1)
        if terminated or truncated:
            break
        assert info["steps"] == hold * decisions
    assert decisions > 1 and info["steps"] <= hold * decisions  # the last may end early


def test_a_held_decision_stops_when_the_game_ends():
    env = GuardingTerritoryEnv(action="continuous", hold=10, time_limit=0.25)
    env.reset(seed=0)
    steps = [env.step(np.array([0.0]))[4]["steps"] for _ in range(3)]
    assert steps == [10, 20, 25]
    with pytest.raises(RuntimeError, match="reset"):
        env.step(np.array([0.0]))


def test_the_defaults_are_unchanged():
    env = GuardingTerritoryEnv()
    assert env.action_space == spaces.Discrete(8)
    assert env.observation_space.dtype == np.float64
    assert (env.action_scale, env.dtype, env.hold) == ("heading", "float64", 1)
    cont = GuardingTerritoryEnv(action="continuous", observation="state")
    assert cont.action_space == spaces.Box(-math.pi, math.pi, (1,), np.float64)
    obs, _ = cont.reset()
    assert obs.dtype == np.float64
    done = False
    while not done:
        i, g = cont.match.obs.seen
        p = cont.config.kernel()
        obs, r, terminated, truncated, info = cont.step(
            np.array([fixed_invader_heading(INVADER_NE, i.x, i.y, g.x, g.y, p)])
        )
        assert isinstance(r, float) and obs.dtype == np.float64
        done = terminated or truncated
    assert info["payoff"] == ne_benchmark("optimal")


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"action_scale": "unit"}, r"action_scale: 'unit' needs action='continuous'"),
        ({"action": "continuous", "action_scale": "radians"},
         r"action_scale: must be one of heading, unit, got 'radians'"),
        ({"dtype": "float16"}, r"dtype: must be one of float64, float32, got 'float16'"),
        ({"hold": 0}, r"hold: must be an integer in \[1, 12000\], got 0"),
        ({"hold": 2.5}, r"hold: must be an integer in \[1, 12000\], got 2.5"),
        ({"hold": True}, r"hold: must be an integer in \[1, 12000\], got True"),
        ({"hold": 20, "time_limit": 0.1}, r"hold: must be an integer in \[1, 10\], got 20"),
    ],
)  # fmt: skip
@pytest.mark.parametrize("env", [GuardingTerritoryEnv, GuardingTerritoryParallelEnv])
def test_bad_options_are_refused_in_one_line(env, kwargs, message):
    with pytest.raises(ConfigError, match=message) as err:
        env(**kwargs)
    assert "\n" not in str(err.value)


def test_the_team_game_refuses_a_held_decision():
    with pytest.raises(ConfigError, match=r"hold: teams='2v1' plays hold=1 only, got 5"):
        GuardingTerritoryParallelEnv(teams="2v1", hold=5)


@pytest.mark.parametrize("observation", ["fuzzy", "state"])
@pytest.mark.parametrize("hold", [1, 25])
def test_gymnasium_check_env_passes_the_deep_options(observation, hold):
    env = GuardingTerritoryEnv(observation=observation, hold=hold, start="random", **DEEP)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        check_env(env, skip_render_check=True)
    assert [str(w.message) for w in caught] == []


@pytest.mark.parametrize("observation", ["fuzzy", "state"])
@pytest.mark.parametrize("hold", [1, 25])
def test_stable_baselines3s_check_env_passes_the_deep_options(observation, hold):
    checker = pytest.importorskip(
        "stable_baselines3.common.env_checker", reason="the deep extra is not installed"
    )
    env = GuardingTerritoryEnv(observation=observation, hold=hold, start="random", **DEEP)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        checker.check_env(env, warn=True)
    assert [str(w.message) for w in caught] == []


def test_gymnasium_check_env_passes_the_deep_options_on_the_robots():
    # hold=1: check_env replays a seeded step after a reset, and a PyBullet world that has
    # played before replays a longer stretch only to about 1e-3 units.
    env = GuardingTerritoryEnv(backend="physics", time_limit=1.0, **DEEP)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        check_env(env, skip_render_check=True)
    env.close()
    assert [str(w.message) for w in caught] == []


@pytest.mark.parametrize("teams", ["1v1", "2v1"])
def test_the_parallel_env_takes_the_deep_options(teams):
    hold = 1 if teams != "1v1" else 25
    env = GuardingTerritoryParallelEnv(teams=teams, hold=hold, **DEEP)
    parallel_api_test(env, num_cycles=50)
    for agent in env.possible_agents:
        assert env.action_space(agent) == spaces.Box(-1.0, 1.0, (1,), np.float32)
        assert env.observation_space(agent).dtype == np.float32
    obs, _ = env.reset(seed=2)
    assert all(o.dtype == np.float32 for o in obs.values()) and env.state().dtype == np.float32


def test_the_parallel_env_holds_both_actions_and_sums_zero_sum_rewards():
    held = GuardingTerritoryParallelEnv(hold=25, **DEEP)
    single = GuardingTerritoryParallelEnv(**DEEP)
    held.reset(seed=4, options={"start": "random"})
    single.reset(seed=4, options={"start": "random"})
    actions = {"invader": np.array([0.2], np.float32), "guard": np.array([-0.6], np.float32)}
    obs, rewards, *_, infos = held.step(actions)
    total = None
    for _ in range(25):
        obs1, r1, *_ = single.step(actions)
        total = r1["invader"] if total is None else total + r1["invader"]
    assert rewards == {"invader": total, "guard": -total} and infos["invader"]["steps"] == 25
    assert all(np.array_equal(obs[a], obs1[a]) for a in obs)
