"""Regret to the NE invader from starts anywhere in the arena (docs/rules.md §7).

A learned invader is judged from many starts at once by its **regret**: per start, its
payoff minus the NE invader's payoff against the same guard from the same start
(``payoff - payoff_NE``; the invader minimises, so a positive regret is what it lost to the
benchmark). :func:`arena_starts` draws the starts from a stream of their own, never the one a
training run draws its starts from; :func:`regret_summary` gives the mean, median, 90th
percentile and maximum with bootstrap 95 % intervals; :func:`plot_regret_map` draws the
regret over the invader's start for a few guard starts.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from learning.experiments.stats import mean_interval
from learning.fql import FQLConfig
from learning.kernel import CompiledGames
from learning.qtable import QTable, Table
from learning.training import TrainingConfig, greedy_payoffs
from sim import atomic
from sim.config import GameConfig
from sim.policies import FIXED_INVADERS, GUARDS, Pose
from sim.starts import ARENA_REGION, legal_start
from sim.validate import ConfigError

_START_STREAM = 1 << 23
"""Spawn key of the evaluation starts' stream (no training run draws from it)."""
BOOTSTRAP = 2000
"""Resamples of each bootstrap interval [-]."""
MAP_GUARDS: tuple[tuple[float, float], ...] = ((5.0, 25.0), (20.0, 15.0), (25.0, 5.0), (10.0, 15.0))
"""Guard starts of the regret map [units]: the paper's test start, on the territory, and two
others."""


def arena_starts(seed: int, n: int) -> list[tuple[Pose, Pose]]:
    """``n`` start pairs anywhere in the arena under the start rules, headings 0, from ``seed``."""
    rng = np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(_START_STREAM,)))
    return [ARENA_REGION.draw(rng) for _ in range(n)]


def invader_payoffs(
    invader: Table | str,
    guard: str,
    starts: Sequence[tuple[Pose, Pose]],
    rng: np.random.Generator,
    game: GameConfig | None = None,
) -> np.ndarray:
    """Payoffs [units] of an invader (a table played greedily, or a fixed one) vs ``guard``."""
    game = game or GameConfig()
    if guard not in GUARDS:
        raise ConfigError(f"guard: regret is measured against a fixed guard ({', '.join(GUARDS)})")
    if isinstance(invader, str):
        games = CompiledGames(game)
        kind, g = FIXED_INVADERS[invader], GUARDS[guard]
        return np.array([games.play(kind, g, i, gs)[2] for i, gs in starts])
    if isinstance(invader, QTable):
        config = TrainingConfig(guard=guard, fql=FQLConfig(defuzz=invader.defuzz))
        tables: tuple[np.ndarray, ...] = (invader.q,)
    else:
        config = TrainingConfig(guard=guard, learner="facl", facl=invader.facl)
        tables = (invader.actor, invader.critic)
    return greedy_payoffs(config, tables, starts, rng, game)


def regret_summary(regrets: np.ndarray, seed: int = 0) -> dict[str, Any]:
    """Mean, median, p90 and max of the per-start regrets [units], with 95 % intervals.

    The mean's interval is Student-t (``mean_half_width``); every statistic also gets a
    percentile-bootstrap interval over the starts (``intervals``).
    """
    r = np.asarray(regrets, dtype=np.float64)
    stats = {
        "mean": np.mean,
        "median": np.median,
        "p90": lambda x, **k: np.percentile(x, 90, **k),
        "max": np.max,
    }
    rng = np.random.default_rng(seed)
    picks = rng.integers(0, r.size, size=(BOOTSTRAP, r.size))
    out: dict[str, Any] = {name: float(f(r)) for name, f in stats.items()}
    out["intervals"] = {}
    for name, f in stats.items():
        boot = f(r[picks], axis=1)
        out["intervals"][name] = [float(np.percentile(boot, 2.5)), float(np.percentile(boot, 97.5))]
    out["mean_half_width"] = mean_interval(r)["half_width"]
    out["n"] = int(r.size)
    out["share_above_0.05"] = float(np.mean(r > 0.05))
    return out


def regret_from_arena(
    invader: Table | str, guard: str, games: int, seed: int, game: GameConfig | None = None
) -> dict[str, Any]:
    """The regret of ``invader`` vs ``guard`` from ``games`` arena starts of ``seed``."""
    starts = arena_starts(seed, games)
    rng = np.random.default_rng(seed)
    payoffs = invader_payoffs(invader, guard, starts, rng, game)
    ne = invader_payoffs("ne", guard, starts, rng, game)
    regrets = payoffs - ne
    return {
        "starts": "arena",
        "games": games,
        "seed": seed,
        "guard": guard,
        "mean_payoff": float(payoffs.mean()),
        "ne_mean_payoff": float(ne.mean()),
        "regret": regret_summary(regrets, seed),
        "per_start": [
            [i.x, i.y, g.x, g.y, float(p), float(n)]
            for (i, g), p, n in zip(starts, payoffs, ne, strict=True)
        ],
    }


def regret_grid(
    invader: Table | str,
    guard: str,
    guard_start: tuple[float, float],
    cells: int = 20,
    game: GameConfig | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Regret [units] over a ``cells`` x ``cells`` grid of invader starts; NaN where illegal.

    Returns ``(centres [units], regret[y, x])``.
    """
    game = game or GameConfig()
    centres = (np.arange(cells) + 0.5) * game.arena / cells
    gx, gy = guard_start
    starts, where = [], []
    for a, y in enumerate(centres):
        for b, x in enumerate(centres):
            if legal_start(x, y, gx, gy, game):
                starts.append((Pose(x, y, 0.0), Pose(gx, gy, 0.0)))
                where.append((a, b))
    rng = np.random.default_rng(0)
    regrets = invader_payoffs(invader, guard, starts, rng, game) - invader_payoffs(
        "ne", guard, starts, rng, game
    )
    grid = np.full((cells, cells), np.nan)
    for (a, b), v in zip(where, regrets, strict=True):
        grid[a, b] = v
    return centres, grid


def plot_regret_map(
    invader: Table | str,
    guard: str,
    path: str | Path,
    guard_starts: Sequence[tuple[float, float]] = MAP_GUARDS,
    cells: int = 20,
    title: str = "",
    game: GameConfig | None = None,
) -> list[np.ndarray]:
    """Draw the regret over the invader's start, one panel per guard start; return the grids."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure
    from matplotlib.patches import Circle

    game = game or GameConfig()
    grids = [regret_grid(invader, guard, g, cells, game)[1] for g in guard_starts]
    fig = Figure(figsize=(3.2 * len(guard_starts) + 1.0, 3.6))
    FigureCanvasAgg(fig)
    axes = fig.subplots(1, len(guard_starts), squeeze=False)[0]
    # The colour scale stops at the 95th percentile: a few starts beside the guard (capture
    # at once, or not) would otherwise wash out the rest.
    values = np.abs(np.concatenate([g.ravel() for g in grids]))
    top = max(0.05, float(np.nanpercentile(values, 95)))
    image = None
    for ax, g, grid in zip(axes, guard_starts, grids, strict=True):
        image = ax.imshow(
            grid, origin="lower", extent=(0, game.arena, 0, game.arena), cmap="RdBu_r",
            vmin=-top, vmax=top,
        )  # fmt: skip
        ax.add_patch(
            Circle((game.territory_x, game.territory_y), game.territory_radius, fill=False)
        )
        ax.plot(*g, marker="s", color="k")
        ax.set_title(f"guard at ({g[0]:g}, {g[1]:g})", fontsize=9)
        ax.set_xticks([0, 15, 30])
        ax.set_yticks([0, 15, 30])
    fig.colorbar(image, ax=list(axes), label="regret to NE [units]")
    fig.suptitle(title or f"regret over the invader's start vs the {guard} guard", fontsize=10)
    with atomic.atomic_path(path, suffix=".png") as tmp:
        fig.savefig(tmp, dpi=110, format="png")
    return grids
