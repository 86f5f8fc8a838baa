"""The batched game as a TorchRL env: specs, groups, ends and resets equal the batch's."""

from __future__ import annotations

import numpy as np
import pytest

torch = pytest.importorskip("torch")
pytest.importorskip("torchrl")

from torchrl.envs.utils import check_env_specs  # noqa: E402

from sim.envs.torchrl import GuardingTerritoryTorchEnv, make_torchrl_env  # noqa: E402
from sim.envs.vector import make_batch  # noqa: E402

SHAPES = [
    dict(teams="2v2", learn="both", starts="arena"),
    dict(teams="1v1", learn="invader", guard="optimal-r", action="discrete"),
    dict(teams="3v2", learn="guard", invader="ne-r", hold=5),
    dict(teams="2v3", learn="invader", starts="test", observation="state", dtype="float64"),
]


@pytest.mark.parametrize("options", SHAPES, ids=lambda o: f"{o['teams']}-{o['learn']}")
def test_specs_pass_torchrl_check(options):
    env = make_torchrl_env(4, seed=0, **options)
    try:
        check_env_specs(env, seed=1)
        groups = {"invader": ["invaders"], "guard": ["guards"], "both": ["invaders", "guards"]}
        assert list(env.group_map) == groups[options["learn"]]
        n, m = (int(x) for x in options["teams"].split("v"))
        sizes = {"invaders": n, "guards": m}
        for group, names in env.group_map.items():
            assert len(names) == sizes[group]
            assert env.full_done_spec[group, "done"].shape == (4, sizes[group], 1)
    finally:
        env.close()


@pytest.mark.parametrize("learn", ["invader", "guard"])
def test_rollout_equals_the_batch_across_resets(learn):
    """TorchRL's step_and_maybe_reset gives the batch's numbers, per agent ends included."""
    options = dict(teams="2v2", learn=learn, starts="arena", hold=40, seed=3)
    env = make_torchrl_env(6, **options)
    ref = make_batch(6, **options)
    group = f"{learn}s"
    rng = np.random.default_rng(7)
    td = env.reset()
    obs, _ = ref.reset()
    np.testing.assert_array_equal(td[group, "observation"].numpy(), obs)
    games_over = agent_only_ends = 0
    for _ in range(80):
        a = rng.uniform(-1, 1, (6, 2, 1)).astype(np.float32)
        td[group, "action"] = torch.from_numpy(a)
        td, td_next = env.step_and_maybe_reset(td)
        obs, rewards, terminated, truncated, info = ref.step(a[..., 0])
        final = np.where(info["done"][:, None, None], info.get("final_observation", 0), obs)
        ends = terminated | truncated
        nxt = td["next", group]
        np.testing.assert_array_equal(nxt["observation"].numpy(), final)
        np.testing.assert_array_equal(nxt["reward"].numpy()[..., 0], rewards.astype(np.float32))
        np.testing.assert_array_equal(nxt["done"].numpy()[..., 0], ends)
        np.testing.assert_array_equal(td_next[group, "observation"].numpy(), obs)
        np.testing.assert_array_equal(td["next", "done"].numpy()[:, 0], info["done"])
        games_over += int(info["done"].sum())
        agent_only_ends += int((ends.any(axis=1) & ~info["done"]).sum())
        td = td_next
    assert games_over >= 5  # games ended and started again
    if learn == "invader":
        assert agent_only_ends >= 1  # an invader finished while its partner played on
    env.close()
    ref.close()


def test_set_seed_gives_game_b_the_seed_s_plus_b():
    env = make_torchrl_env(5, teams="2v2", starts="arena", seed=0)
    env.set_seed(11)
    td = env.reset()
    ref = make_batch(5, teams="2v2", starts="arena", seed=11)
    obs, _ = ref.reset()
    np.testing.assert_array_equal(td["invaders", "observation"].numpy(), obs)
    env.close()


def test_bad_actions_are_refused_and_nothing_moves():
    env = GuardingTerritoryTorchEnv(make_batch(3, teams="2v2", seed=0))
    td = env.reset()
    before = env.batch.inv.copy()
    td["invaders", "action"] = torch.full((3, 2, 1), float("nan"))
    with pytest.raises(ValueError, match="actions: must be finite"):
        env.step(td)
    np.testing.assert_array_equal(env.batch.inv, before)
    env.close()


def test_benchmarl_tasks_build_the_batch_with_their_defaults():
    pytest.importorskip("benchmarl")
    from sim.envs.benchmarl import GuardingTerritoryTask
    from sim.util.validate import ConfigError

    task = GuardingTerritoryTask.GUARDS_2V2.get_task()
    env = task.get_env_fun(num_envs=3, continuous_actions=False, seed=4, device="cpu")()
    assert task.group_map(env) == {"guards": ["guard_0", "guard_1"]}
    assert env.batch.invader == "ne" and env.batch.hold == 25 and env.batch.action == "discrete"
    assert task.max_steps(env) == -(-env.batch.config.max_steps // 25)
    assert list(task.action_spec(env).keys()) == ["guards"]
    check_env_specs(env, seed=0)
    env.close()
    other = GuardingTerritoryTask.INVADERS_2V2.get_task(config={"hold": 5, "teams": "3v2"})
    assert other.config["hold"] == 5 and other.config["guard"] == "optimal"
    with pytest.raises(ConfigError, match="config: unknown key 'speed'"):
        GuardingTerritoryTask.BOTH_2V2.get_task(config={"speed": 2})
