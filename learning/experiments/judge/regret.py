"""Regret of a learning invader: to the best analytic invader per start (docs/rules.md §8).

A learned invader is judged from many starts at once by its **regret**: per start, its
payoff minus the best analytic invader's payoff against the same guard from the same start
(the lowest of ``ne``, ``ne-r`` and ``straight`` there; the invader minimises, so a positive
regret is what it lost to the best strategy we know, a negative one a start where it beat
them all). Beside it, the regret to the NE invader alone, as earlier versions reported it.

- :func:`judged_regret` and :func:`runs_regret`: on the league's fixed start sets ``arena``
  and ``contested`` (:mod:`learning.experiments.judge.league`), against the NE-based and the
  radius-aware guard (``territory evaluate --starts arena|contested``, ``territory train
  --region arena``);
- :func:`regret_from_arena`: the regret to NE from ``n`` starts of a stream of each seed's
  own, for searches that choose a setting (their seeds never draw the league's starts);
- :func:`plot_regret_map`: the regret to the best analytic invader over the invader's start,
  for a few guard starts.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from learning.deep_policy import DeepPolicy, Network, PredictPolicy
from learning.experiments.judge.league import (
    ANALYTIC_INVADERS,
    Entrant,
    League,
    analytic,
    best_analytic,
    contested_indices,
    play_league,
    regret,
    start_set,
)
from learning.fql import FQLConfig
from learning.kernels.pair import CompiledGames
from learning.qtable import QTable, Table
from learning.train.config import TrainingConfig
from learning.train.invader import greedy_payoffs
from sim.core.config import GameConfig
from sim.core.policies import FIXED_INVADERS, GUARDS, Pose
from sim.core.starts import ARENA_REGION, legal_start
from sim.util import atomic
from sim.util.stats import mean_interval
from sim.util.validate import ConfigError

REGRET_GUARDS = ("optimal", "optimal-r")
"""The guards a learning invader's regret is reported against: NE-based and radius-aware."""
REGRET_SETS = ("arena", "contested")
"""The start sets the regret of a training run is reported on."""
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
    """The regret to NE of ``invader`` vs ``guard`` from ``games`` starts of ``seed``'s stream.

    For searches (their own seeds); a reported figure is on the league's sets
    (:func:`judged_regret`).
    """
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


def map_starts(
    guard_start: tuple[float, float], cells: int, game: GameConfig
) -> tuple[np.ndarray, list[tuple[Pose, Pose]], list[tuple[int, int]]]:
    """A map's starts: the invader at each legal cell centre [units], the guard at its start.

    Returns the cell centres, the start pairs (headings 0) and each pair's ``(row, column)``.
    """
    centres = (np.arange(cells) + 0.5) * game.arena / cells
    gx, gy = guard_start
    starts, where = [], []
    for a, y in enumerate(centres):
        for b, x in enumerate(centres):
            if legal_start(x, y, gx, gy, game):
                starts.append((Pose(x, y, 0.0), Pose(gx, gy, 0.0)))
                where.append((a, b))
    return centres, starts, where


def regret_grid(
    invader: Table | str,
    guard: str,
    guard_start: tuple[float, float],
    cells: int = 20,
    game: GameConfig | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Regret [units] to the best analytic invader over a grid of invader starts (NaN: illegal).

    Returns ``(centres [units], regret[y, x])``.
    """
    game = game or GameConfig()
    centres, starts, where = map_starts(guard_start, cells, game)
    rng = np.random.default_rng(0)
    best = np.min([invader_payoffs(a, guard, starts, rng, game) for a in FIXED_INVADERS], axis=0)
    regrets = invader_payoffs(invader, guard, starts, rng, game) - best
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
    fig.colorbar(image, ax=list(axes), label="regret to the best analytic invader [units]")
    fig.suptitle(title or f"regret over the invader's start vs the {guard} guard", fontsize=10)
    with atomic.atomic_path(path, suffix=".png") as tmp:
        fig.savefig(tmp, dpi=110, format="png")
    return grids


def regret_league(
    invaders: Sequence[Table | Network | str],
    starts_name: str,
    guards: Sequence[str] = REGRET_GUARDS,
    games: int | None = None,
    game: GameConfig | None = None,
    workers: int = 1,
) -> tuple[League, list[str]]:
    """Every analytic invader and ``invaders`` against analytic ``guards`` on a start set.

    ``games`` keeps the set's first ``games`` starts (default: all). Returns the league and
    the labels of ``invaders`` in it (``table-K`` or ``network-K`` for the K-th, else the name).
    """
    starts = start_set(starts_name, game=game)
    if games is not None:
        if not 1 <= games <= len(starts):
            raise ConfigError(
                f"--games: the {starts_name} set holds {len(starts)} starts; give 1..{len(starts)}"
            )
        starts = starts[:games]
    for g in guards:
        if g not in GUARDS:
            raise ConfigError(
                f"guard: regret is measured against a fixed guard ({', '.join(GUARDS)})"
            )
    entrants = analytic("invader")
    labels = []
    for k, inv in enumerate(invaders):
        if isinstance(inv, str):
            if inv not in FIXED_INVADERS:
                raise ConfigError(f"invader: one of {', '.join(FIXED_INVADERS)}, got {inv!r}")
            labels.append(inv)
        else:
            labels.append(
                f"{'network' if isinstance(inv, PredictPolicy | DeepPolicy) else 'table'}-{k}"
            )
            entrants.append(Entrant(labels[-1], "invader", None, inv))
    opponents = [Entrant(g, "guard", g) for g in guards]
    league = play_league(entrants, opponents, starts, starts_name, game=game, workers=workers)
    return league, labels


def judged_regret(
    invader: Table | Network | str,
    starts_name: str,
    guards: Sequence[str] = REGRET_GUARDS,
    games: int | None = None,
    game: GameConfig | None = None,
    workers: int = 1,
) -> dict[str, Any]:
    """One invader's regret on a start set against each of ``guards`` (docs/rules.md §8).

    ``{"start_set", "n_starts", "guards": {g: {"to_best_analytic": {mean, half_width, p90,
    max, beats_every_analytic, n}, "to_benchmark": {...}, "mean_payoff"}}, "rows": [...]}``;
    ``rows`` are the per-start payoffs (:func:`regret_rows`).
    """
    league, (label,) = regret_league([invader], starts_name, guards, games, game, workers)
    return {
        "start_set": starts_name,
        "n_starts": len(league.starts),
        "guards": {g: regret(league, "invader", label, g) for g in guards},
        "rows": regret_rows(league, label),
    }


REGRET_COLUMNS = (
    "guard", "start", "invader_x", "invader_y", "guard_x", "guard_y", "payoff", "ne", "ne_r",
    "straight", "best_analytic", "regret", "regret_to_ne",
)  # fmt: skip
"""Header of ``regret.csv``: a row per guard and start [units]."""


def regret_rows(league: League, label: str) -> list[list[Any]]:
    """Per guard and start: the poses, the invader's payoff, each analytic's, the regrets.

    The analytic invaders' payoffs in :data:`REGRET_COLUMNS` order (``ne``, ``ne-r``,
    ``straight``).
    """
    best, _ = best_analytic(league, "invader")
    a = league.index("invader", label)
    analytic_rows = [league.index("invader", n) for n in ANALYTIC_INVADERS]
    rows = []
    for g, grd in enumerate(league.guards):
        for k, s in enumerate(league.starts):
            i0, g0 = s.pair
            mine = float(league.payoffs[a, g, k])
            by = [float(league.payoffs[r, g, k]) for r in analytic_rows]
            rows.append(
                [grd.label, k, i0.x, i0.y, g0.x, g0.y, mine, *by, float(best[g, k]),
                 mine - float(best[g, k]), mine - by[0]]
            )  # fmt: skip
    return rows


def runs_regret(
    tables: Sequence[Table | str],
    guards: Sequence[str] = REGRET_GUARDS,
    game: GameConfig | None = None,
    workers: int = 1,
    sets: Sequence[str] = REGRET_SETS,
    games: int | None = None,
) -> dict[str, Any]:
    """The regret of a training run's tables on ``arena`` and ``contested``, over the runs.

    ``{SET: {"n_starts", GUARD: {"to_best_analytic": {"mean", "p90", "max",
    "beats_every_analytic"}, "to_benchmark": {...}}}}``: each statistic is one value per table
    (over that set's starts), then its mean and 95 % interval over the tables
    (:func:`~sim.util.stats.mean_interval`). ``games`` keeps each set's first
    ``games`` starts (default: all; the contested starts are then read off the arena league).
    """
    leagues: dict[str, League] = {}
    labels: list[str] = []
    if games is None and set(sets) <= {"arena", "contested"}:
        arena, labels = regret_league(list(tables), "arena", guards, game=game, workers=workers)
        every = {
            "arena": arena,
            "contested": arena.subset(contested_indices(game=game), "contested"),
        }
        leagues = {name: every[name] for name in sets}
    else:
        for name in sets:
            leagues[name], labels = regret_league(list(tables), name, guards, games, game, workers)
    out: dict[str, Any] = {}
    for name, league in leagues.items():
        record: dict[str, Any] = {"n_starts": len(league.starts)}
        for g in guards:
            per = [regret(league, "invader", label, g) for label in labels]
            record[g] = {
                to: {
                    q: mean_interval([r[to][q] for r in per])
                    for q in ("mean", "p90", "max", "beats_every_analytic")
                }
                for to in ("to_best_analytic", "to_benchmark")
            }
        out[name] = record
    return out
