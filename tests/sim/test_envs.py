"""The Gymnasium and PettingZoo interfaces: API checks, seeding, pickling, rendering."""

import importlib
import importlib.util
import pickle
import sys
import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env
from gymnasium.utils.passive_env_checker import env_render_passive_checker
from pettingzoo.test import parallel_api_test, parallel_seed_test

from learning.fuzzy import default_rule_base
from learning.train.invader import ne_benchmark
from sim.core.policies import INVADER_NE, fixed_invader_heading
from sim.envs.gymnasium import ENV_ID, GuardingTerritoryEnv
from sim.envs.pettingzoo import GuardingTerritoryParallelEnv, parallel_env
from sim.envs.view import DisplayError
from sim.physics import PhysicsParams
from sim.util.validate import ConfigError

VARIANTS = [
    (backend, obs, act)
    for backend in ("kinematic", "physics")
    for obs in ("fuzzy", "state")
    for act in ("discrete", "continuous")
]
# check_env recommends a [-1, 1] action Box; the heading is in radians on purpose.
EXPECTED = ("we recommend using a symmetric and normalized space",)
SHORT = 2.0  # time limit of physics variants [s], to keep the checks fast


def kwargs(backend, obs="fuzzy", act="discrete", **extra):
    base = {"backend": backend, "observation": obs, "action": act}
    if backend == "physics":
        base["time_limit"] = SHORT
    return {**base, **extra}


def unexpected(caught):
    return [str(w.message) for w in caught if not any(e in str(w.message) for e in EXPECTED)]


@pytest.mark.parametrize(("backend", "obs", "act"), VARIANTS)
def test_check_env_passes_every_variant(backend, obs, act):
    env = gym.make(ENV_ID, **kwargs(backend, obs, act)).unwrapped
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        # Rendering is checked below: check_env would open every declared mode, "human" too.
        check_env(env, skip_render_check=True)
    env.close()
    assert unexpected(caught) == []


def rollout(env, seed, steps, start="random"):
    obs, info = env.reset(seed=seed, options={"start": start})
    env.action_space.seed(seed)
    rows = [(obs, info)]
    for _ in range(steps):
        obs, r, terminated, truncated, info = env.step(env.action_space.sample())
        rows.append((obs, r, terminated, truncated, info))
        if terminated or truncated:
            break
    return rows


def same(a, b):
    assert len(a) == len(b)
    for x, y in zip(a, b, strict=True):
        for u, v in zip(x, y, strict=True):
            if isinstance(u, np.ndarray):
                assert np.array_equal(u, v)
            else:
                assert u == v


@pytest.mark.parametrize("backend", ["kinematic", "physics"])
def test_same_seed_same_rollout(backend):
    # The physics default has start jitter and tracker noise: both must follow the seed.
    make = lambda: gym.make(ENV_ID, **kwargs(backend, "state", "continuous"))  # noqa: E731
    a, b = make(), make()
    first = rollout(a, 7, 150)
    same(first, rollout(b, 7, 150))
    # A seeded reset after other games starts over; another seed differs.
    rollout(a, 3, 10)
    same(first, rollout(a, 7, 150))
    assert not np.array_equal(first[0][0], rollout(b, 8, 0)[0][0])
    if backend == "physics":  # from a fixed start, jitter and tracker noise follow the seed
        fixed = [a.reset(seed=s, options={"start": "fixed"})[0] for s in (7, 7, 8)]
        assert np.array_equal(fixed[0], fixed[1]) and not np.array_equal(fixed[0], fixed[2])
    a.close()
    b.close()


def test_kinematic_env_survives_pickling_mid_game():
    env = GuardingTerritoryEnv(start="random", action="continuous")
    rollout(env, 11, 40)
    copy = pickle.loads(pickle.dumps(env))
    env.action_space.seed(5)
    copy.action_space.seed(5)
    for _ in range(300):
        action = env.action_space.sample()
        same([env.step(action)], [copy.step(action)])


@pytest.mark.parametrize("backend", ["kinematic", "physics"])
def test_rgb_array_frame_has_the_documented_shape(backend):
    env = gym.make(ENV_ID, **kwargs(backend), render_mode="rgb_array", render_size=96)
    env.reset(seed=0)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        frame = env_render_passive_checker(env.unwrapped)
    assert unexpected(caught) == []
    assert frame.shape == (96, 96, 3) and frame.dtype == np.uint8
    # Top-down, +y up: the invader (red) at (5, 5) is in the lower-left quadrant.
    red = (frame[:, :, 0] > 150) & (frame[:, :, 1] < 80) & (frame[:, :, 2] < 80)
    rows, cols = np.nonzero(red)
    assert rows.size > 0 and rows.min() > 48 and cols.max() < 48
    env.close()


@pytest.mark.parametrize("backend", ["kinematic", "physics"])
@pytest.mark.parametrize("make", [GuardingTerritoryEnv, GuardingTerritoryParallelEnv])
def test_human_mode_without_a_display_fails_clearly(monkeypatch, backend, make):
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    monkeypatch.setattr(sys, "platform", "linux")
    if make is GuardingTerritoryEnv:
        with pytest.raises(DisplayError, match="rgb_array"):
            make(backend=backend, render_mode="human")
        return
    # The parallel env declares rgb_array only and fails at the first frame, with a warning
    # when built: PettingZoo's render_test builds every env with "human" to read its modes.
    with pytest.warns(UserWarning, match="rgb_array"):
        env = make(backend=backend, render_mode="human")
    assert env.metadata["render_modes"] == ["rgb_array"]
    with pytest.raises(DisplayError, match="rgb_array"):
        env.reset(seed=0)
    env.close()


def test_human_window_follows_a_kinematic_game(monkeypatch):
    # No display here: pretend there is one and let matplotlib draw off screen (Agg).
    import matplotlib.pyplot as plt

    plt.switch_backend("agg")
    monkeypatch.setenv("DISPLAY", ":0")
    monkeypatch.setattr(plt, "get_backend", lambda: "TkAgg")
    monkeypatch.setattr(plt, "show", lambda **_: None)
    monkeypatch.setattr(plt, "pause", lambda _: None)
    env = GuardingTerritoryEnv(render_mode="human", time_limit=1.0)
    for _ in range(2):
        env.reset(seed=0)
        for _ in range(50):
            env.step(3)
        assert env.render() is None
    line, dot, xs, _ = env._viewer._view._paths["invader"]
    assert len(xs) == 52  # the second game only: start, 50 steps, the extra render
    assert line.get_xdata()[0] == 5.0 and len(dot.get_xdata()) == 1
    env.close()


def ne_episode(env):
    """Play one episode with the NE heading (``observation="state"``, continuous actions)."""
    obs, _ = env.reset(seed=0)
    p = env.config.kernel()
    done = False
    while not done:
        ix, iy, _, gx, gy, _ = obs
        heading = fixed_invader_heading(INVADER_NE, ix, iy, gx, gy, p)
        obs, _, terminated, truncated, info = env.step(np.array([heading]))
        done = terminated or truncated
    return terminated, info


def test_fixed_ne_heading_through_the_env_matches_the_native_benchmark():
    # The env's order of a step is the native loop's: the NE invader's payoff, to the bit.
    env = GuardingTerritoryEnv(observation="state", action="continuous")
    terminated, info = ne_episode(env)
    assert info["payoff"] == ne_benchmark("optimal")
    assert terminated and info["outcome"] == "captured"


def test_time_limit_truncates_and_reward_is_eq_12():
    env = GuardingTerritoryEnv(time_limit=0.05, reward_k=3.0, reward_j=0.5)
    env.reset(seed=0)
    before = env.match.obs.seen
    for _ in range(5):
        _, _, terminated, truncated, info = env.step(3)
    assert (terminated, truncated, info["outcome"], info["steps"]) == (False, True, "timeout", 5)
    with pytest.raises(RuntimeError, match="reset"):
        env.step(3)
    env.reset()
    _, r, *_ = env.step(3)
    after = env.match.obs.seen
    d = lambda a, b: float(np.hypot(a.x - b.x, a.y - b.y))  # noqa: E731
    t = type(before.invader)(20.0, 15.0, 0.0)
    expected = 3.0 * (d(before.invader, t) - d(after.invader, t)) - 0.5 * (
        d(before.invader, before.guard) - d(after.invader, after.guard)
    )
    assert r == pytest.approx(expected, abs=1e-12)


def test_reset_options_choose_the_starts():
    env = GuardingTerritoryEnv(observation="state")
    obs, _ = env.reset(seed=0, options={"invader_start": (7, 7), "guard_start": (5, 25, 1.0)})
    assert list(obs) == [7.0, 7.0, 0.0, 5.0, 25.0, 1.0]
    obs, _ = env.reset(options={"start": "random"})
    assert 6 <= obs[0] <= 10 and 6 <= obs[1] <= 15 and 0 <= obs[3] <= 10 and 20 <= obs[4] <= 30
    with pytest.raises(ValueError, match="arena"):
        env.reset(options={"invader_start": (40, 5)})
    # The guard may start in the territory it guards; the invader may not.
    obs, _ = env.reset(options={"guard_start": (20, 15)})
    assert list(obs[3:5]) == [20.0, 15.0]
    with pytest.raises(ValueError, match=r"invader_start.*territory"):
        env.reset(options={"invader_start": (19, 15)})
    with pytest.raises(ValueError, match=r"guard_start.*capture distance"):
        GuardingTerritoryEnv(guard_start=(6, 6))


@pytest.mark.parametrize(("backend", "obs", "act"), VARIANTS)
def test_parallel_api_and_seed_tests_pass(backend, obs, act):
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        env = parallel_env(**kwargs(backend, obs, act, start="random"))
        parallel_api_test(env, num_cycles=300)
        env.close()
        parallel_seed_test(lambda: parallel_env(**kwargs(backend, obs, act)), num_cycles=300)
    assert unexpected(caught) == []


def test_parallel_rewards_are_zero_sum_and_agents_leave_together():
    env = GuardingTerritoryParallelEnv(time_limit=0.03)
    obs, infos = env.reset(seed=1)
    assert set(obs) == set(infos) == {"invader", "guard"}
    assert env.state() in env.state_space
    for _ in range(3):
        _, rewards, _, truncs, infos = env.step({"invader": 3, "guard": 7})
        assert rewards["guard"] == -rewards["invader"]
    assert truncs == {"invader": True, "guard": True} and env.agents == []
    assert infos["guard"]["outcome"] == "timeout"


@pytest.mark.parametrize(
    ("module", "hidden"),
    [("sim.envs.gymnasium", "gymnasium"), ("sim.envs.pettingzoo", "pettingzoo")],
)
def test_missing_optional_dependency_names_the_extra(monkeypatch, module, hidden):
    monkeypatch.setitem(sys.modules, hidden, None)
    monkeypatch.delitem(sys.modules, module)
    with pytest.raises(ImportError, match=r"pip install \.\[gym\]"):
        importlib.import_module(module)


@pytest.mark.parametrize("name", ["paper", "improved"])
def test_gym_training_reproduces_the_native_study(monkeypatch, name):
    from scripts.examples import train_fql_gym as script

    for guard in ("optimal", "irrational"):
        # The actor-critic decides every 50 steps: more epochs for it to learn something.
        epochs = 3 if name == "paper" else 6
        mine = script.run(epochs=epochs, seed=0, guard=guard, preset_name=name)
        ref = script.native(epochs=epochs, seed=0, guard=guard, preset_name=name)
        assert np.array_equal(mine.test_payoffs, ref.test_payoffs)
        assert np.array_equal(mine.q, ref.q) and mine.steps == ref.steps
        fresh = script.study_config(guard, epochs, 0, name, 0).new_tables(default_rule_base())[0]
        assert not np.array_equal(mine.q, fresh)  # it learned


def test_physics_params_are_passed_through():
    env = GuardingTerritoryEnv(backend="physics", physics=PhysicsParams.ideal(), time_limit=0.5)
    obs, _ = env.reset(seed=0)
    # Ideal tracker, no jitter: the invader sees the paper's test start (metres and back).
    np.testing.assert_allclose(obs, GuardingTerritoryEnv().reset(seed=0)[0], atol=1e-9)
    env.close()


def test_the_environment_plays_on_the_mujoco_robots():
    from sim.physics.mujoco.backend import MujocoBackend

    env = GuardingTerritoryEnv(
        backend="physics", physics=PhysicsParams.ideal(engine="mujoco"), time_limit=0.5
    )
    obs, _ = env.reset(seed=0)
    assert isinstance(env.match.backend, MujocoBackend)
    np.testing.assert_allclose(obs, GuardingTerritoryEnv().reset(seed=0)[0], atol=1e-9)
    env.close()


def test_robot_contact_is_a_parameter_of_both_environments():
    def ne_payoff(**kw):
        env = GuardingTerritoryEnv(
            backend="physics",
            physics=PhysicsParams.ideal(),
            observation="state",
            action="continuous",
            **kw,
        )
        _, info = ne_episode(env)
        env.close()
        return info["payoff"]

    # The touch rule ends the game by contact, far from where the centre rule does.
    assert ne_payoff(robot_contact="capture") > ne_payoff() + 0.5
    assert parallel_env(backend="physics", robot_contact="capture").match.physics.robot_contact == (
        "capture"
    )
    with pytest.raises(ValueError, match="robot_contact"):
        GuardingTerritoryEnv(robot_contact="capture")  # kinematic: there are no bodies
    with pytest.raises(ValueError, match="robot_contact: must be one of pass, capture"):
        GuardingTerritoryEnv(backend="physics", robot_contact="touch")


@pytest.mark.parametrize(
    ("options", "phrase"),
    [({"gaurd": "optimal"}, "gaurd: not an option of guarding_territory_v0"),
     ({"guard": "optimal"}, "guard: the guard is an agent"), ({"hold": 0}, "hold")],
)  # fmt: skip
def test_the_parallel_env_takes_the_single_envs_options_by_name(options, phrase):
    with pytest.raises(ConfigError, match=phrase):
        parallel_env(**options)
    env = parallel_env(observation="state", action="continuous", hold=5, reward_k=3.0)
    assert (env.hold, env.observation_kind, env.action_kind) == (5, "state", "continuous")
    assert env.match.weights == (3.0, 1.0)
