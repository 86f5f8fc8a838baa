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

:func:`plot_guard_payoff_map` draws a learned guard's payoff over the invader's start, for a
few guard starts, beside ``optimal-r``'s and their difference.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from learning.experiments.judge.exploitability import JUDGE_SETS
from learning.experiments.judge.league import (
    ANALYTIC_GUARDS,
    ANALYTIC_INVADERS,
    Entrant,
    Start,
    analytic,
    best_analytic,
    play_league,
    start_set,
)
from learning.experiments.judge.regret import MAP_GUARDS, map_starts
from learning.qtable import Table
from sim.core.config import GameConfig
from sim.util import atomic
from sim.util.stats import mean_interval

PRIOR_GUARD = "optimal-r"
"""The analytic guard a learned guard's payoff map is drawn beside (the strongest we know)."""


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


def guard_payoff_grids(
    table: Table,
    invader: str,
    guard_start: tuple[float, float],
    cells: int = 20,
    game: GameConfig | None = None,
    workers: int = 1,
) -> tuple[np.ndarray, np.ndarray]:
    """A learned guard's and ``optimal-r``'s payoffs [units] over a grid of invader starts.

    Against the analytic ``invader``, the guard at ``guard_start`` [units], headings 0;
    returns ``payoff[guard, y, x]`` (row 0 the table, row 1 ``optimal-r``; NaN: illegal start).
    """
    game = game or GameConfig()
    centres, pairs, where = map_starts(guard_start, cells, game)
    starts = [Start((i,), (g,)) for i, g in pairs]
    guards = [Entrant("learned", "guard", None, table), Entrant(PRIOR_GUARD, "guard", PRIOR_GUARD)]
    league = play_league(
        [Entrant(invader, "invader", invader)], guards, starts, "grid", game=game, workers=workers
    )
    grid = np.full((2, cells, cells), np.nan)
    for k, (a, b) in enumerate(where):
        grid[:, a, b] = league.payoffs[0, :, k]
    return centres, grid


def plot_guard_payoff_map(
    table: Table,
    invader: str,
    path: str | Path,
    guard_starts: Sequence[tuple[float, float]] = MAP_GUARDS,
    cells: int = 20,
    title: str = "",
    game: GameConfig | None = None,
    workers: int = 1,
) -> list[np.ndarray]:
    """Draw a learned guard's payoff over the invader's start beside ``optimal-r``'s.

    One column per guard start; rows: the learned guard, ``optimal-r``, their difference
    (learned minus ``optimal-r``: red where the learned guard does better, for it maximises).
    Returns the grids (``payoff[guard, y, x]`` per guard start).
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure
    from matplotlib.patches import Circle

    game = game or GameConfig()
    grids = [guard_payoff_grids(table, invader, g, cells, game, workers)[1] for g in guard_starts]
    payoffs = np.concatenate([g.ravel() for g in grids])
    low, high = np.nanpercentile(payoffs, [2, 98])
    diffs = np.concatenate([(g[0] - g[1]).ravel() for g in grids])
    # As in the regret map: the 95th percentile bounds the scale, so a few starts beside the
    # guard (capture at once, or not) do not wash out the rest.
    top = max(0.05, float(np.nanpercentile(np.abs(diffs), 95)))
    n = len(guard_starts)
    fig = Figure(figsize=(3.0 * n + 1.6, 8.4))
    FigureCanvasAgg(fig)
    axes = fig.subplots(3, n, squeeze=False)
    rows = ("learned guard", f"{PRIOR_GUARD} guard", f"learned minus {PRIOR_GUARD}")
    images = []
    for col, (g, grid) in enumerate(zip(guard_starts, grids, strict=True)):
        layers = (grid[0], grid[1], grid[0] - grid[1])
        for row, (layer, label) in enumerate(zip(layers, rows, strict=True)):
            ax = axes[row, col]
            scale = {"vmin": -top, "vmax": top, "cmap": "RdBu_r"} if row == 2 else {
                "vmin": low, "vmax": high, "cmap": "viridis",
            }  # fmt: skip
            image = ax.imshow(layer, origin="lower", extent=(0, game.arena, 0, game.arena), **scale)
            if col == 0:
                images.append(image)
                ax.set_ylabel(label, fontsize=9)
            ax.add_patch(
                Circle((game.territory_x, game.territory_y), game.territory_radius, fill=False)
            )
            ax.plot(*g, marker="s", color="k")
            ax.set_xticks([0, 15, 30])
            ax.set_yticks([0, 15, 30])
            if row == 0:
                ax.set_title(f"guard at ({g[0]:g}, {g[1]:g})", fontsize=9)
    fig.colorbar(images[0], ax=list(axes[:2].ravel()), label="payoff [units]")
    fig.colorbar(images[2], ax=list(axes[2]), label="difference [units]")
    fig.suptitle(title or f"guard payoff over the invader's start vs the {invader} invader")
    with atomic.atomic_path(path, suffix=".png") as tmp:
        fig.savefig(tmp, dpi=100, format="png")
    return grids
