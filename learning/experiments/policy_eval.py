"""Evaluating any invader policy ``predict(obs) -> action`` as the toolkit's tables are.

A policy trained through the Gymnasium environment (``scripts/train_sb3.py``: PPO or SAC from
Stable-Baselines3) is only a callable from an observation to an action; this module plays it
greedily against a fixed guard, with no deep RL library in it, from

- the paper's test start ((5, 5) vs (5, 25), headings 0), on the kinematic model;
- ``n`` starts drawn from the paper's training region (:class:`sim.starts.TrainingRegion`,
  from ``numpy.random.default_rng(start_seed)``), the NE invader from the same starts beside;
- the test start on the robots (the physics backend, default physics), a few games, each in a
  fresh physics world, whose start jitter and tracker noise come from ``reset(seed=s_k)``
  with ``s_k`` drawn from ``SeedSequence(robot_seed)``: the NE invader plays the same games
  (paired: the same jitter and noise draws).

The policy plays through the environment with the options it was trained with
(:data:`DEEP_ENV` and its ``hold``); the NE invader plays one heading per control period
(``hold=1``), as every other table of the toolkit compares with it.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from typing import Any

import numpy as np

from learning.experiments.stats import compact_interval, mean_interval
from sim.config import DEFAULT_GUARD_START, DEFAULT_INVADER_START
from sim.envs import GuardingTerritoryEnv, unit_action
from sim.policies import FIXED_INVADERS, fixed_invader_heading
from sim.starts import TrainingRegion

Predict = Callable[[np.ndarray], Any]
"""A policy: an observation to an action of the environment's action space."""

DEEP_ENV: dict[str, Any] = {
    "observation": "fuzzy",
    "action": "continuous",
    "action_scale": "unit",
    "dtype": "float32",
}
"""The environment options deep RL libraries expect: float32 ``(theta, d1, d2)`` observations,
a float32 ``Box(-1, 1)`` action standing for the heading ``pi a`` [rad]."""

TEST_START: dict[str, tuple[float, float, float]] = {
    "invader_start": (*DEFAULT_INVADER_START, 0.0),
    "guard_start": (*DEFAULT_GUARD_START, 0.0),
}
"""The paper's test start [units, rad]."""


def play(
    env: GuardingTerritoryEnv,
    predict: Predict,
    options: Mapping[str, Any] | None = None,
    seed: int | None = None,
) -> dict[str, Any]:
    """One greedy game of ``predict`` in ``env``; the final ``info`` (``payoff`` [units] ...)."""
    obs, info = env.reset(seed=seed, options=dict(options or {}))
    decisions = 0
    while True:
        obs, _, terminated, truncated, info = env.step(predict(obs))
        decisions += 1
        if terminated or truncated:
            return {**info, "decisions": decisions}


def ne_predict(env: GuardingTerritoryEnv) -> Predict:
    """The NE invader (docs/rules.md §2) as a policy of ``env``: from the poses it sees.

    It reads the state the invader sees in ``env`` (not the observation: the fuzzy inputs
    do not give the invader's position), as an action of ``env``'s continuous action space.
    """
    match, p = env.match, env.match.config.kernel()
    kind = FIXED_INVADERS["ne"]

    def predict(_obs: np.ndarray) -> np.ndarray:
        i, g = match.obs.seen
        heading = fixed_invader_heading(kind, i.x, i.y, g.x, g.y, p)
        if env.action_scale == "unit":
            return unit_action(heading)
        return np.array([heading])

    return predict


def state_ne_predict(obs: np.ndarray) -> np.ndarray:
    """The NE invader from a ``state`` observation ``[ix, iy, iphi, gx, gy, gphi]``, unit action.

    A policy that is a pure function of the observation (as a trained network is): the
    stand-in the tests evaluate in place of a trained one.
    """
    from sim.config import GameConfig

    p = GameConfig().kernel()
    ix, iy, _, gx, gy, _ = (float(v) for v in obs)
    return unit_action(fixed_invader_heading(FIXED_INVADERS["ne"], ix, iy, gx, gy, p))


def training_starts(n: int, seed: int) -> list[dict[str, tuple[float, float, float]]]:
    """``n`` starts from the paper's training region, drawn from ``default_rng(seed)``.

    As ``reset`` options (``invader_start``, ``guard_start``: x, y [units], heading [rad]).
    """
    rng = np.random.default_rng(seed)
    starts = []
    for _ in range(n):
        i, g = TrainingRegion().draw(rng)
        starts.append({"invader_start": (i.x, i.y, i.phi), "guard_start": (g.x, g.y, g.phi)})
    return starts


def robot_seeds(games: int, seed: int) -> list[int]:
    """The ``reset`` seeds of the robots' games: ``SeedSequence(seed)`` words, one a game."""
    return [int(s) for s in np.random.SeedSequence(seed).generate_state(games)]


def evaluate(
    make_predict: Callable[[GuardingTerritoryEnv], Predict],
    env_options: Mapping[str, Any],
    *,
    guard: str = "optimal",
    starts: int = 20,
    start_seed: int = 100,
    robot_games: int = 3,
    robot_seed: int = 100,
) -> dict[str, Any]:
    """A policy's figures: test start, training-region starts, robots (module docstring).

    ``make_predict(env)`` gives the policy for an environment (a trained network ignores the
    env; the NE invader reads it); ``env_options`` the environment's options (``DEEP_ENV``,
    ``hold``). ``robot_games=0`` skips the robots. Payoffs [units] (paper eq. 1).
    """
    out: dict[str, Any] = {}
    env = GuardingTerritoryEnv(guard=guard, **env_options)
    try:
        predict = make_predict(env)
        test = play(env, predict, TEST_START)
        out["test"] = {k: test[k] for k in ("payoff", "outcome", "steps", "decisions")}
        games = [play(env, predict, s) for s in training_starts(starts, start_seed)]
    finally:
        env.close()
    payoffs = [g["payoff"] for g in games]
    out["region"] = {
        **mean_interval(payoffs),
        "payoffs": payoffs,
        "reached": sum(g["outcome"] == "reached" for g in games),
        "start_seed": start_seed,
    }
    if robot_games > 0:
        games = [
            robot_game(make_predict, env_options, guard, s)
            for s in robot_seeds(robot_games, robot_seed)
        ]
        payoffs = [g["payoff"] for g in games]
        out["robots"] = {
            **mean_interval(payoffs),
            "payoffs": payoffs,
            "outcomes": [g["outcome"] for g in games],
            "robot_seed": robot_seed,
            "gap": float(np.mean(payoffs)) - out["test"]["payoff"],
        }
    return out


def robot_game(
    make_predict: Callable[[GuardingTerritoryEnv], Predict],
    env_options: Mapping[str, Any],
    guard: str,
    seed: int,
) -> dict[str, Any]:
    """One game on the robots from the test start, in a fresh physics world.

    A fresh world per game: a PyBullet world reset in the middle of a game was seen to
    replay a seeded game only to about 1e-3 units, so a game could depend on the games
    before it; in a fresh world it depends on its seed alone.
    """
    robots = GuardingTerritoryEnv(guard=guard, backend="physics", **env_options)
    try:
        return play(robots, make_predict(robots), TEST_START, seed)
    finally:
        robots.close()


def evaluate_ne(**kwargs: Any) -> dict[str, Any]:
    """The NE invader's figures from the same starts and robot games (``hold=1``)."""
    return evaluate(ne_predict, {"action": "continuous"}, **kwargs)


def summarise(values: list[float], decimals: int = 3) -> str:
    """``mean +- half width (n=N)`` of a 95 % t interval, or the one value (thousands split)."""
    return compact_interval(mean_interval(values), decimals, grouping=",")
