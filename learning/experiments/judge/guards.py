"""Learned guards judged from anywhere: every analytic invader, on the test and arena starts.

A learned guard trained against one invader from one start is judged (docs/rules.md §8)
against every analytic invader (``ne``, ``ne-r``, ``straight``) on the ``test`` start and on
the ``arena`` set, beside the analytic guards from the very same starts. Per start set and
invader:

- ``learned``: the mean over the tables of each table's mean payoff [units] (95 % interval
  over the tables) and ``per_table``;
- ``optimal``, ``optimal-r``, ``irrational``: each analytic guard's mean from the same starts;
- ``best_analytic``: the mean over starts of the best analytic guard per start (``A_G``);
- ``above``: how many tables beat each analytic guard's mean, and the per-start best;
- ``regret``: the guard's regret ``A_G - payoff`` (mean over starts per table; then over the
  tables), and the share of starts where a table beat every analytic guard.

A claim that a learned guard beats an analytic one holds where ``above`` says so on ``arena``
against both ``ne`` and ``ne-r``; what holds only on ``test`` is only that.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from learning.experiments.judge.exploitability import JUDGE_SETS
from learning.experiments.judge.league import (
    ANALYTIC_GUARDS,
    ANALYTIC_INVADERS,
    Entrant,
    analytic,
    best_analytic,
    play_league,
    start_set,
)
from learning.qtable import Table
from sim.util.stats import mean_interval


def judge_guards(
    tables: Sequence[Table],
    sets: Sequence[str] = JUDGE_SETS,
    invaders: Sequence[str] = ANALYTIC_INVADERS,
    workers: int = 1,
    games: int | None = None,
) -> dict[str, Any]:
    """Guard tables against analytic ``invaders`` on each start set (see the module).

    ``games`` keeps each set's first ``games`` starts (default: all).
    """
    if not tables:
        raise ValueError("judge_guards: no tables")
    out: dict[str, Any] = {}
    for name in sets:
        starts = start_set(name)[:games]
        learned = [Entrant(f"table-{k}", "guard", None, t) for k, t in enumerate(tables)]
        guards = [*analytic("guard"), *learned]
        invs = [Entrant(i, "invader", i) for i in invaders]
        league = play_league(invs, guards, starts, name, workers=workers)
        best, _ = best_analytic(league, "guard")  # [i, s]
        n_a = len(ANALYTIC_GUARDS)
        record: dict[str, Any] = {"n_starts": len(starts)}
        for a, inv in enumerate(invaders):
            mine = league.payoffs[a, n_a:]  # [table, s]
            means = mine.mean(axis=1)
            analytic_means = {
                g: float(league.payoffs[a, b].mean()) for b, g in enumerate(ANALYTIC_GUARDS)
            }
            regret = best[a][None, :] - mine
            record[inv] = {
                "learned": mean_interval(means),
                "per_table": [float(v) for v in means],
                **analytic_means,
                "best_analytic": float(best[a].mean()),
                "above": {
                    **{g: int(np.sum(means > v)) for g, v in analytic_means.items()},
                    "best_analytic": int(np.sum(means > best[a].mean())),
                },
                "regret": mean_interval(regret.mean(axis=1)),
                "beats_every_analytic": mean_interval(np.mean(regret < 0.0, axis=1)),
            }
        out[name] = record
    return out
