"""The PettingZoo team env: agents per player, finished invaders leave, the API test passes."""

import numpy as np
import pytest

pytest.importorskip("pettingzoo")
from pettingzoo.test import parallel_api_test

from sim.envs.pettingzoo import parallel_env
from sim.util.validate import ConfigError


def test_a_3v2_env_passes_the_parallel_api_test():
    parallel_api_test(parallel_env(teams="3v2"), num_cycles=400)
    env = parallel_env(teams="3v2", observation="state", action="continuous", start="random")
    parallel_api_test(env, num_cycles=400)
    assert env.state().shape == (15,) and env.state_space.contains(env.state())


def test_a_finished_invader_leaves_the_agents():
    env = parallel_env(teams="3v2", action="continuous")
    obs, _ = env.reset(seed=0)
    assert env.agents == ["invader_0", "invader_1", "invader_2", "guard_0", "guard_1"]
    left = {}
    step = 0
    while env.agents:
        # Invaders head for T (theta of their fuzzy observation), guards away from the arena.
        actions = {a: np.array([obs[a][0] if a.startswith("invader") else 1.5]) for a in env.agents}
        live = list(env.agents)
        obs, rewards, terms, truncs, infos = env.step(actions)
        step += 1
        assert set(rewards) == set(terms) == set(live)
        for agent in live:
            if terms[agent] or truncs[agent]:
                assert agent not in env.agents and agent not in left
                left[agent] = (step, infos[agent])
            else:
                assert agent in env.agents
    invaders = [left[f"invader_{i}"] for i in range(3)]
    assert all(info["outcome"] == "reached" for _, info in invaders)
    # The invaders finish at different steps; the guards only when the last one has.
    assert len({s for s, _ in invaders}) > 1
    assert left["guard_0"][0] == max(s for s, _ in invaders) == left["guard_1"][0]
    assert left["guard_0"][1]["reached"] == 3


def test_team_env_refusals():
    with pytest.raises(ConfigError, match="teams"):
        parallel_env(teams="2x2")
    with pytest.raises(ConfigError, match="backend"):
        parallel_env(teams="2v2", backend="physics")
    assert parallel_env().possible_agents == ["invader", "guard"]  # 1v1 unchanged
