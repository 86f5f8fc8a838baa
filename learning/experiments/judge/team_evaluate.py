"""A shared table played greedily by a whole invader team for several games (docs/rules.md §6).

The team form of :mod:`learning.experiments.judge.evaluate` on the kinematic model: every invader
plays the same table against the guard team from the team's default starts; game ``k``
breaks FQL's ties with its own stream (child ``k`` of the seed), so the games are the same
whatever ran before. Writes ``games.csv``, ``trajectories.png`` (the first game) and
``summary.json``, beside the pairwise-NE team's game from the same starts.
"""

from __future__ import annotations

import io
from pathlib import Path
from typing import Any

import numpy as np

from learning.experiments.infra.outdir import claim
from learning.experiments.judge.evaluate import MARKER
from learning.qtable import Table
from learning.train.team import greedy_team_games, team_benchmark
from sim.core.config import GameConfig
from sim.team.game import TeamRecord
from sim.util import atomic
from sim.util.limits import MAX_GAMES
from sim.util.stats import sample_sd
from sim.util.validate import check_int


def evaluate_team_table(
    table: Table, teams: str, guard: str, games: int = 10, seed: int = 0
) -> list[TeamRecord]:
    """``games`` greedy team games of ``table`` against the ``guard`` team (recorded)."""
    check_int("games", games, 1, MAX_GAMES)
    return greedy_team_games(table, teams, guard, games, seed, record=True)


def team_evaluation_summary(
    records: list[TeamRecord], teams: str, guard: str, seed: int
) -> dict[str, Any]:
    """Mean and spread of the team payoff, reached counts, the NE team beside them."""
    payoffs = np.array([r.team_payoff for r in records])
    ne = team_benchmark(teams, guard)
    return {
        "teams": teams,
        "backend": "kinematic",
        "guard": guard,
        "games": len(records),
        "seed": seed,
        "mean": float(payoffs.mean()),
        "std": sample_sd(payoffs),
        "payoffs": [float(v) for v in payoffs],
        "reached": [r.reached for r in records],
        "reached_mean": float(np.mean([r.reached for r in records])),
        # Every game's invaders, as `territory play --teams` gives one game's.
        "invaders": [r.summary()["invaders"] for r in records],
        "ne_payoff": ne.team_payoff,
        "ne_reached": ne.reached,
    }


def write_team_evaluation(
    records: list[TeamRecord], out: Path, teams: str, guard: str, seed: int
) -> dict[str, Any]:
    """Write the evaluation's files into ``out`` together (:func:`sim.util.atomic.staged_dir`)."""
    from sim.plotting import plot_team_game  # matplotlib: only when a figure is drawn

    claim(Path(out), MARKER)
    summary = team_evaluation_summary(records, teams, guard, seed)
    buf = io.StringIO()
    buf.write("game,payoff,reached,outcomes,duration_s,steps\n")
    for k, r in enumerate(records):
        buf.write(
            f"{k + 1},{r.team_payoff:.17g},{r.reached},{' '.join(r.outcomes)},"
            f"{r.duration_s:.2f},{r.steps}\n"
        )
    out = Path(out)
    summary["files"] = {
        "games": str(out / "games.csv"),
        "trajectories": str(out / "trajectories.png"),
        "summary": str(out / "summary.json"),
    }
    with atomic.staged_dir(out) as stage:
        atomic.write_text(stage / "games.csv", buf.getvalue())
        plot_team_game(
            records[0],
            GameConfig(),
            stage / "trajectories.png",
            title=f"{teams}: shared table vs {guard} guard team, game 1 of {len(records)}",
        )
        atomic.write_json(stage / MARKER, {"kind": "evaluation", "backend": "kinematic"})
        atomic.write_json(stage / "summary.json", summary)
    return summary
