"""The SB3 adapter of the batch: SB3's own DummyVecEnv of single envs gives the same numbers."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("stable_baselines3")
from stable_baselines3.common.vec_env import DummyVecEnv

from sim.core.config import GameConfig
from sim.envs.gymnasium import GuardingTerritoryEnv
from sim.envs.sb3 import BatchVecEnv
from sim.envs.vector import make_batch
from sim.util.validate import ConfigError

DEEP = {"action": "continuous", "action_scale": "unit", "dtype": "float32"}
SHORT = GameConfig(time_limit=3.0)


def test_batch_vec_env_equals_dummy_vec_env_of_single_envs():
    envs = 3
    ours = BatchVecEnv(make_batch(envs, starts="training", hold=5, config=SHORT, **DEEP))
    theirs = DummyVecEnv(
        [lambda: GuardingTerritoryEnv(start="random", hold=5, config=SHORT, **DEEP)] * envs
    )
    assert ours.observation_space == theirs.observation_space
    assert ours.action_space == theirs.action_space
    ours.seed(30)
    theirs.seed(30)
    np.testing.assert_array_equal(ours.reset(), theirs.reset())
    rng = np.random.default_rng(2)
    ends = 0
    for _ in range(300):
        actions = rng.uniform(-1, 1, (envs, 1)).astype(np.float32)
        o1, r1, d1, i1 = ours.step(actions)
        o2, r2, d2, i2 = theirs.step(actions)
        np.testing.assert_array_equal(o1, o2)
        np.testing.assert_array_equal(r1, r2)
        assert r1.dtype == r2.dtype and d1.tolist() == d2.tolist()
        for a, b in zip(i1, i2, strict=True):
            assert a["payoff"] == b["payoff"] and a["outcome"] == b["outcome"]
            assert a["steps"] == b["steps"]
            assert a.get("TimeLimit.truncated", False) == b.get("TimeLimit.truncated", False)
            if "terminal_observation" in b:
                np.testing.assert_array_equal(a["terminal_observation"], b["terminal_observation"])
        ends += int(d1.sum())
    assert ends >= envs
    assert ours.control_steps > 300 * envs  # hold 5: up to five periods a step
    ours.close()


def test_ppo_trains_through_the_batch():
    from stable_baselines3 import PPO

    env = BatchVecEnv(make_batch(8, starts="arena", hold=25, seed=0, **DEEP))
    model = PPO("MlpPolicy", env, n_steps=32, batch_size=64, n_epochs=1, seed=0, device="cpu")
    model.learn(total_timesteps=512)
    assert model.num_timesteps >= 512
    action, _ = model.predict(env.reset(), deterministic=True)
    assert action.shape == (8, 1)


def test_more_than_one_agent_is_refused():
    with pytest.raises(ConfigError, match=r"^batch: "):
        BatchVecEnv(make_batch(2, teams="2v2", learn="invader"))
