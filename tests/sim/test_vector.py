"""The batched game: game ``b`` of a batch is, bit for bit, the single env seeded ``S + b``."""

from __future__ import annotations

import math

import numpy as np
import pytest

from sim.core.config import GameConfig
from sim.core.inputs import HEADINGS
from sim.core.policies import FIXED_INVADERS, GUARDS, fixed_invader_heading, guard_heading
from sim.core.starts import ARENA_REGION, TrainingRegion
from sim.envs.vector import MAX_ENVS, make_batch
from sim.team.rules import (
    TEAM_GUARDS,
    TEAM_INVADERS,
    guard_headings,
    invader_headings,
    new_team_workspace,
    pair_tables,
)
from sim.util.validate import ConfigError

pytest.importorskip("pettingzoo")
from sim.envs.pettingzoo import GuardingTerritoryParallelEnv

SHORT = GameConfig(time_limit=4.0)
"""Games of at most 400 periods: several automatic resets in a short test."""
REGIONS = {"training": TrainingRegion(), "arena": ARENA_REGION, "test": None}


def fixed_heading(env, role: str, k: int, kind: str) -> float:
    """The fixed side's desired heading [rad] in the reference env, from the rules themselves."""
    if env._team is None:  # 1v1: the two-player policies
        i, g = env.match._truth()
        p = env.config.kernel()
        if role == "guard":
            return guard_heading(GUARDS[kind], i.x, i.y, g.x, g.y, p)
        return fixed_invader_heading(FIXED_INVADERS[kind], i.x, i.y, g.x, g.y, p)
    team = env._team
    ws = new_team_workspace()
    out = np.zeros(8)
    p = env.config.kernel()
    if role == "guard":
        code = TEAM_GUARDS[kind]
        if kind != "irrational":
            pair_tables(team.inv, team.status, team.grd, p, ws, kind == "optimal-r")
        guard_headings(code, team.inv, team.status, team.grd, ws, out)
    else:
        code = TEAM_INVADERS[kind]
        if kind != "straight":
            pair_tables(team.inv, team.status, team.grd, p, ws, kind == "ne-r")
        invader_headings(code, team.inv, team.status, team.m, p, ws, out)
    return float(out[k])


class Reference:
    """One single PettingZoo env (hold 1) driven as game ``b`` of a batch is."""

    def __init__(self, teams, learn, invader, guard, starts, observation, dtype, seed):
        region = REGIONS[starts]
        self.env = GuardingTerritoryParallelEnv(
            teams=teams, observation=observation, action="continuous", dtype=dtype,
            start="fixed" if region is None else "random", region=region, config=SHORT,
        )  # fmt: skip
        self.learn, self.invader, self.guard = learn, invader, guard
        names = self.env.possible_agents
        self.agents = [a for a in names if self._learns(a)]
        self.obs, _ = self.env.reset(seed=seed)

    def _learns(self, agent: str) -> bool:
        role = agent.split("_")[0]
        return self.learn == "both" or self.learn == role

    def step(self, headings: dict[str, float], hold: int):
        """One decision: ``hold`` periods of the learners' headings (fewer if the game ends)."""
        env = self.env
        rewards = dict.fromkeys(self.agents, 0.0)
        final = None
        for _ in range(hold):
            actions = {}
            for agent in env.agents:
                role, k = [*agent.split("_"), "0"][:2]
                if self._learns(agent):
                    actions[agent] = np.array([headings[agent]])
                else:
                    kind = self.guard if role == "guard" else self.invader
                    actions[agent] = np.array([fixed_heading(env, role, int(k), kind)])
            obs, r, term, trunc, _ = env.step(actions)
            for agent in obs:
                if agent in rewards:
                    self.obs[agent] = obs[agent]
                    rewards[agent] += r[agent]
            self.term = {**getattr(self, "term", {}), **term}
            self.trunc = {**getattr(self, "trunc", {}), **trunc}
            if not env.agents:
                break
        ends = ([self.term.get(a, False) for a in self.agents],
                [self.trunc.get(a, False) for a in self.agents])  # fmt: skip
        if not env.agents:
            final = np.array([self.obs[a] for a in self.agents])
            self.obs, _ = env.reset()
            self.term, self.trunc = {}, {}
        return rewards, ends, final

    def observation(self) -> np.ndarray:
        return np.array([self.obs[a] for a in self.agents])


CASES = [
    # teams, learn, invader, guard, starts, observation, action, hold
    ("1v1", "invader", "ne", "optimal", "training", "fuzzy", "discrete", 1),
    ("1v1", "guard", "ne-r", "optimal", "arena", "state", "continuous", 3),
    ("1v1", "both", "ne", "optimal", "test", "fuzzy", "continuous", 2),
    ("1v2", "invader", "ne", "optimal-r", "training", "fuzzy", "continuous", 1),
    ("2v1", "guard", "straight", "optimal", "training", "fuzzy", "discrete", 1),
    ("2v2", "both", "ne", "optimal", "arena", "fuzzy", "discrete", 1),
    ("2v2", "invader", "ne", "irrational", "test", "state", "continuous", 4),
    ("2v3", "guard", "ne", "optimal", "arena", "fuzzy", "continuous", 2),
    ("3v2", "invader", "ne-r", "optimal", "training", "fuzzy", "discrete", 1),
    ("3v3", "both", "ne", "optimal", "training", "state", "continuous", 1),
    ("3v3", "guard", "ne-r", "optimal-r", "arena", "fuzzy", "discrete", 3),
]


@pytest.mark.parametrize(("teams", "learn", "invader", "guard", "starts", "observation",
                          "action", "hold"), CASES)  # fmt: skip
def test_batch_equals_single_envs(teams, learn, invader, guard, starts, observation, action, hold):
    games, seed, dtype = 3, 40, "float64" if observation == "state" else "float32"
    batch = make_batch(
        games, teams=teams, learn=learn, invader=invader, guard=guard, starts=starts, seed=seed,
        action=action, hold=hold, observation=observation, dtype=dtype, config=SHORT,
    )  # fmt: skip
    refs = [Reference(teams, learn, invader, guard, starts, observation, dtype, seed + b)
            for b in range(games)]  # fmt: skip
    obs, _ = batch.reset()
    for b, ref in enumerate(refs):
        np.testing.assert_array_equal(obs[b], ref.observation())
    rng = np.random.default_rng(7)
    resets = 0
    for _ in range(500 // hold + 20):
        if action == "discrete":
            actions = rng.integers(0, 8, size=(games, batch.num_agents))
            heads = np.array(HEADINGS)[actions]
        else:
            actions = rng.uniform(-1.0, 1.0, size=(games, batch.num_agents)).astype(np.float32)
            heads = math.pi * actions.astype(np.float64)
        obs, rew, term, trunc, info = batch.step(actions)
        for b, ref in enumerate(refs):
            r, (t, u), final = ref.step(dict(zip(ref.agents, heads[b], strict=True)), hold)
            assert len(ref.agents) == batch.num_agents
            assert rew[b].tolist() == [r[a] for a in ref.agents]
            assert term[b].tolist() == t and trunc[b].tolist() == u
            assert bool(info["done"][b]) == (final is not None)
            if final is not None:
                resets += 1
                np.testing.assert_array_equal(info["final_observation"][b], final)
            np.testing.assert_array_equal(obs[b], ref.observation())
    assert resets >= games  # every game ended and started again at least once
    batch.close()


def test_gymnasium_env_equals_batch_game():
    """``1v1`` with a fixed guard: the Gymnasium env (its own hold and guard) gives the bits."""
    import gymnasium

    from sim.envs.gymnasium import GuardingTerritoryEnv

    for guard in GUARDS:
        batch = make_batch(2, learn="invader", guard=guard, seed=5, hold=3, action="continuous",
                           dtype="float64", config=SHORT)  # fmt: skip
        options = {"action": "continuous", "action_scale": "unit", "start": "random"}
        envs = [GuardingTerritoryEnv(guard=guard, hold=3, config=SHORT, **options)
                for _ in range(2)]  # fmt: skip
        obs, _ = batch.reset()
        single = [env.reset(seed=5 + b)[0] for b, env in enumerate(envs)]
        np.testing.assert_array_equal(obs[:, 0], np.array(single))
        rng = np.random.default_rng(1)
        for _ in range(200):
            a = rng.uniform(-1, 1, size=(2, 1)).astype(np.float32)
            obs, rew, term, trunc, info = batch.step(a)
            for b, env in enumerate(envs):
                o, r, t, u, _ = env.step(a[b])
                assert rew[b, 0] == r and term[b, 0] == t and trunc[b, 0] == u
                if t or u:
                    np.testing.assert_array_equal(info["final_observation"][b, 0], o)
                    o, _ = env.reset()
                np.testing.assert_array_equal(obs[b, 0], o)
        assert isinstance(envs[0], gymnasium.Env)


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"num_envs": 0}, "num_envs"),
        ({"num_envs": MAX_ENVS + 1}, "num_envs"),
        ({"teams": "9v1"}, "teams"),
        ({"learn": "nobody"}, "learn"),
        ({"guard": "sleepy"}, "guard"),
        ({"invader": "fast"}, "invader"),
        ({"starts": "moon"}, "starts"),
        ({"action": "joystick"}, "action"),
        ({"hold": 0}, "hold"),
    ],
)
def test_bad_configuration_is_one_line_naming_the_field(kwargs, field):
    args = {"num_envs": 2, **kwargs}
    with pytest.raises(ConfigError, match=rf"^{field}: ") as err:
        make_batch(**args)
    assert "\n" not in str(err.value)


def test_bad_actions_are_refused_before_any_game_moves():
    batch = make_batch(4, teams="2v2", learn="both", seed=0)
    batch.reset()
    before = (batch.inv.copy(), batch.steps.copy())
    bad = [
        np.zeros((4, 3), dtype=np.float32),  # wrong shape
        np.zeros((4, 4), dtype=np.int64),  # wrong dtype for continuous
        np.full((4, 4), np.nan, dtype=np.float32),  # NaN
    ]
    for actions in bad:
        with pytest.raises(ValueError, match=r"^actions: "):
            batch.step(actions)
    discrete = make_batch(2, action="discrete", seed=0)
    discrete.reset()
    for actions in (np.full((2, 1), 8), np.full((2, 1), 0.5)):
        with pytest.raises(ValueError, match=r"^actions: "):
            discrete.step(actions)
    np.testing.assert_array_equal(batch.inv, before[0])
    np.testing.assert_array_equal(batch.steps, before[1])


def test_threads_give_the_same_games():
    kwargs = {"teams": "2v2", "learn": "both", "seed": 11, "starts": "arena", "config": SHORT}
    one = make_batch(300, threads=1, **kwargs)
    two = make_batch(300, threads=2, **kwargs)
    one.reset()
    two.reset()
    rng = np.random.default_rng(3)
    for _ in range(150):
        a = rng.uniform(-1, 1, size=(300, 4)).astype(np.float32)
        r1, r2 = one.step(a), two.step(a)
        for x, y in zip(r1[:4], r2[:4], strict=True):
            np.testing.assert_array_equal(x, y)
    one.close()
    two.close()


@pytest.mark.parametrize(
    "options",
    [
        {"start": "random", "action": "discrete", "hold": 1},
        {"start": "random", "action": "continuous", "action_scale": "unit", "dtype": "float32",
         "hold": 7, "guard": "optimal-r"},
        {"start": "fixed", "observation": "state", "action": "continuous", "guard": "irrational",
         "hold": 3},
    ],
)  # fmt: skip
def test_make_vec_entry_point_equals_sync(options):
    """``make_vec(vector_entry_point)`` is ``make_vec(sync)``: every output, across autoresets."""
    import gymnasium

    import sim.envs.gymnasium  # noqa: F401  (registers the env)

    kwargs = {"num_envs": 4, "time_limit": 3.0, **options}
    fast = gymnasium.make_vec("GuardingTerritory-v0", vectorization_mode="vector_entry_point",
                              **kwargs)  # fmt: skip
    sync = gymnasium.make_vec("GuardingTerritory-v0", vectorization_mode="sync", **kwargs)
    assert type(fast).__name__ == "GuardingTerritoryVectorEnv"
    assert fast.single_observation_space == sync.single_observation_space
    assert fast.single_action_space == sync.single_action_space
    out_f, out_s = fast.reset(seed=21), sync.reset(seed=21)
    np.testing.assert_array_equal(out_f[0], out_s[0])
    sync.action_space.seed(5)
    ends = 0
    for _ in range(400):
        actions = sync.action_space.sample()
        f, s = fast.step(actions), sync.step(actions)
        for x, y in zip(f[:4], s[:4], strict=True):
            assert x.dtype == y.dtype
            np.testing.assert_array_equal(x, y)
        assert f[4].keys() == s[4].keys()
        for key in s[4]:
            np.testing.assert_array_equal(f[4][key], s[4][key])
        ends += int(np.sum(f[2] | f[3]))
    assert ends >= 4
    fast.close()
    sync.close()


def test_sim_exports_make_batch():
    import sim

    assert sim.make_batch is make_batch
    with pytest.raises(AttributeError):
        sim.no_such_name  # noqa: B018


@pytest.mark.physics
def test_the_vector_entry_point_puts_the_robots_in_workers():
    import gymnasium

    import sim.envs.gymnasium  # noqa: F401  (registers the env)

    envs = gymnasium.make_vec("GuardingTerritory-v0", num_envs=2, backend="physics",
                              vectorization_mode="vector_entry_point", start="random")  # fmt: skip
    try:
        assert isinstance(envs, gymnasium.vector.AsyncVectorEnv)
        obs, _ = envs.reset(seed=3)
        assert obs.shape == (2, 3) and not np.array_equal(obs[0], obs[1])
        _, rewards, _, _, info = envs.step(np.array([3, 3]))
        assert rewards.shape == (2,) and set(info["outcome"]) <= {"running", "captured"}
    finally:
        envs.close()


@pytest.mark.parametrize("backend", ["kinematic", "physics"])
def test_the_vector_entry_point_refuses_a_name_the_single_env_does_not_take(backend):
    from sim.envs.gym_vector import make_vector_env

    with pytest.raises(ConfigError, match=r"^gaurd: not an option of GuardingTerritory-v0$"):
        make_vector_env(2, backend=backend, gaurd="optimal")


def test_place_starts_games_from_given_poses_and_checks_them():
    batch = make_batch(2, teams="2v2", seed=0)
    inv = [((5.0, 5.0, 0.0), (8.0, 5.0, 0.0))] * 2
    grd = [((5.0, 25.0, 0.0), (20.0, 25.0, 0.0))] * 2
    with pytest.raises(ConfigError, match="before reset"):
        batch.place([0], inv[:1], grd[:1])
    batch.place([0, 1], inv, grd)
    np.testing.assert_array_equal(batch.inv[1], np.array(inv[1]))
    assert batch.started and (batch.steps == 0).all()
    far = [((5.0, 5.0, 0.0), (5.0, 25.5, 0.0))]  # invader 1 within capture distance of guard 0
    with pytest.raises(ConfigError, match=r"invaders\[0\]"):
        batch.place([1], far, grd[:1])
    batch.close()
