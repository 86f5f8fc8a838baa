"""PettingZoo's own test functions on every team shape and option set of the parallel env.

Many multi-agent libraries train through the AEC API, which ``parallel_to_aec`` gives from a
parallel env; PettingZoo's ``api_test`` checks it (Python ``bool`` terminations among the
rest), ``parallel_api_test`` and ``parallel_seed_test`` the parallel env itself.
"""

from __future__ import annotations

import pytest
from pettingzoo.test import api_test, parallel_api_test, parallel_seed_test, render_test
from pettingzoo.utils import parallel_to_aec

from sim.envs.pettingzoo import parallel_env
from sim.envs.view import DisplayError

SHAPES = ("1v1", "2v1", "1v2", "2v2", "3v2", "3v3")
OPTIONS = [
    {},
    {"observation": "state"},
    {"action": "continuous"},
    {"action": "continuous", "action_scale": "unit", "dtype": "float32"},
    {"start": "random"},
]


@pytest.mark.parametrize("teams", SHAPES)
@pytest.mark.parametrize("options", OPTIONS, ids=lambda o: ",".join(map(str, o.values())) or "-")
def test_the_aec_and_parallel_suites_pass(teams, options):
    api_test(parallel_to_aec(parallel_env(teams=teams, **options)), num_cycles=150)
    parallel_api_test(parallel_env(teams=teams, **options), num_cycles=150)
    parallel_seed_test(lambda: parallel_env(teams=teams, **options), num_cycles=150)


@pytest.mark.parametrize("teams", ("1v1", "2v1", "3v2"))
def test_pettingzoos_render_test_passes_headless(teams, monkeypatch):
    # render_test builds the env with render_mode="human" to read the declared modes, then
    # plays a whole AEC episode in each: here rgb_array only, so it must pass with no display.
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)

    def make(render_mode=None):
        return parallel_to_aec(
            parallel_env(teams=teams, render_mode=render_mode, render_size=48, time_limit=2.0)
        )

    with pytest.warns(UserWarning, match="rgb_array"):
        render_test(make)


def test_a_held_decision_passes_the_suites():
    # Decisions held several control periods: the two-player env (teams play hold=1).
    api_test(parallel_to_aec(parallel_env(hold=5, start="random")), num_cycles=150)
    parallel_seed_test(lambda: parallel_env(hold=5, start="random"), num_cycles=150)


def test_the_physics_robots_pass_the_aec_suite():
    # The two-player env on the physics backend (teams play on the kinematic model).
    env = parallel_to_aec(parallel_env(backend="physics", time_limit=1.0))
    api_test(env, num_cycles=60)
    env.close()


def test_an_8v8_game_passes_the_aec_suite():
    api_test(parallel_to_aec(parallel_env(teams="8v8")), num_cycles=60)


def test_terminations_are_python_bools_in_a_team_game():
    env = parallel_env(teams="3v2")
    env.reset(seed=1)
    while env.agents:
        actions = {a: env.action_space(a).sample() for a in env.agents}
        _, _, terms, truncs, _ = env.step(actions)
        assert all(type(v) is bool for v in (*terms.values(), *truncs.values()))


def test_a_team_game_renders_top_down_frames():
    env = parallel_env(teams="3v2", render_mode="rgb_array", render_size=120)
    assert env.metadata["render_modes"] == ["rgb_array"]
    env.reset(seed=0)
    first = env.render()
    assert first.shape == (120, 120, 3) and first.dtype.name == "uint8"
    for _ in range(200):
        env.step({a: env.action_space(a).sample() for a in env.agents})
    assert (env.render() != first).any()  # the players moved
    env.close()
    with pytest.warns(UserWarning, match="rgb_array"):
        human = parallel_env(teams="3v2", render_mode="human")
    human.reset(seed=0)
    with pytest.raises(DisplayError, match="rgb_array only"):
        human.render()
    assert parallel_env(teams="2v2").render() is None  # no render_mode: nothing, a warning


def test_rendered_frames_make_a_gif(tmp_path):
    from PIL import Image

    from sim.physics.view import frames_gif

    env = parallel_env(teams="2v1", render_mode="rgb_array", render_size=64)
    env.reset(seed=2)
    for k, agent in enumerate(env.possible_agents):
        env.action_space(agent).seed(k)
    frames = [env.render()]
    for _ in range(3):
        for _ in range(150):  # far enough apart that no two frames are the same
            if env.agents:
                env.step({a: env.action_space(a).sample() for a in env.agents})
        frames.append(env.render())
    assert frames_gif(frames, tmp_path / "e.gif", fps=5) == 4
    with Image.open(tmp_path / "e.gif") as gif:
        assert gif.n_frames == 4 and gif.size == (64, 64)
    with pytest.raises(ValueError, match="at least one frame"):
        frames_gif([], tmp_path / "none.gif")
    assert not (tmp_path / "none.gif").exists()
