"""A deep RL invader judged as the toolkit's tables are: from starts no training drew, on robots.

A policy trained through the Gymnasium environment (``scripts/examples/train_sb3.py``: PPO or
SAC from Stable-Baselines3) is a :class:`learning.deep_policy.DeepPolicy` (or any
:class:`learning.deep_policy.PredictPolicy`, such as the tests' stand-in); this module plays it
greedily, with no deep RL library in it:

- ``test``: the paper's test start, against every analytic guard (the league's ``test`` set);
- ``arena`` and ``contested``: the league's start sets (docs/rules.md §8), drawn from a stream
  no training, tuning or best-response code draws from, against the NE-based and the
  radius-aware guard, judged by the regret to the best analytic invader per start
  (:func:`learning.experiments.judge.regret.judged_regret`), each start's payoffs kept;
- ``robots``: the test start on the robots (the physics backend, default physics), game ``k``
  drawing its start jitter and tracker noise from child ``k`` of ``robot_seed``, against the
  kinematic model with the very same start jitter (the tables' sim-to-real gap,
  :func:`learning.experiments.judge.evaluate.evaluate_table` with
  :func:`sim.registry.jittered_model`): the gap is robots minus that model, game by game.

:func:`evaluate_ne` gives the NE invader's figures from the same starts and games.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from learning.deep_policy import Network
from learning.experiments.judge.evaluate import evaluate_table
from learning.experiments.judge.league import analytic, play_league, start_set
from learning.experiments.judge.regret import REGRET_GUARDS, judged_regret
from sim.registry import jittered_model
from sim.util.stats import compact_interval, mean_interval

JUDGE_SETS = ("arena", "contested")
"""The start sets a deep policy's regret is reported on."""
ROBOT_SEED = 2024
"""Default root seed of the robot games (no training seed: those are 100-102)."""


def evaluate(
    policy: Network | str,
    robot_games: int = 10,
    robot_seed: int = ROBOT_SEED,
    workers: int = 1,
    games: int | None = None,
) -> dict[str, Any]:
    """A policy's figures (module docstring); ``"ne"`` for the NE invader's.

    ``games`` keeps the first ``games`` starts of each judged set (default: all);
    ``robot_games=0`` skips the robots. Payoffs [units] (paper eq. 1).
    """
    from learning.experiments.judge.league import Entrant

    out: dict[str, Any] = {}
    entrants = analytic("invader")
    label = policy if isinstance(policy, str) else "policy"
    if not isinstance(policy, str):
        entrants.append(Entrant(label, "invader", None, policy))
    test = play_league(entrants, analytic("guard"), start_set("test"), "test")
    a = test.index("invader", label)
    out["test"] = {
        g.label: {"payoff": float(test.payoffs[a, b, 0]), "outcome": str(test.outcomes[a, b, 0])}
        for b, g in enumerate(test.guards)
    }
    for name in JUDGE_SETS:
        judged = judged_regret(policy, name, REGRET_GUARDS, games, workers=workers)
        out[name] = {k: judged[k] for k in ("start_set", "n_starts", "guards", "rows")}
    if robot_games > 0:
        out["robots"] = robots(policy, robot_games, robot_seed, workers)
    return out


def robots(policy: Network | str, games: int, seed: int, workers: int = 1) -> dict[str, Any]:
    """Robot games from the test start and the same games on the model with start jitter."""
    on_robots = evaluate_table(policy, "optimal", "physics", games, seed, workers=workers)  # type: ignore[arg-type]
    on_model = evaluate_table(policy, "optimal", "kinematic", games, seed, world=jittered_model)  # type: ignore[arg-type]
    gaps = on_robots.payoffs - on_model.payoffs
    return {
        "guard": "optimal",
        "seed": seed,
        **mean_interval(on_robots.payoffs),
        "payoffs": [float(v) for v in on_robots.payoffs],
        "outcomes": [r.outcome for r in on_robots.records],
        "model_payoffs": [float(v) for v in on_model.payoffs],
        "gap": mean_interval(gaps),
    }


def evaluate_ne(**kwargs: Any) -> dict[str, Any]:
    """The NE invader's figures from the same starts and robot games."""
    return evaluate("ne", **kwargs)


def summarise(values: list[float] | np.ndarray, decimals: int = 3) -> str:
    """``mean +- half width (n=N)`` of a 95 % t interval, or the one value (thousands split)."""
    return compact_interval(mean_interval(list(values)), decimals, grouping=",")
