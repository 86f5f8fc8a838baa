"""What an online session leaves on disk; every file but the checkpoint is a view of it.

Layout of a session directory::

    checkpoint.npz       THE state: Q-table, generator states, game count, log, last game
                         (learning.experiments.infra.checkpoint: atomic,
                         sha256-checked); resume reads only this
    session.json         the SessionConfig
    games.csv            one row per game (GAME_COLUMNS), rewritten after every game
    qtable.npz           the current Q-table (learning.qtable format, with provenance); not
                         written when only the guard learns
    guard.npz            a learning guard's current tables (a guard table file: role guard)
    summary.json         headline numbers (session_summary)
    payoff_per_game.png  payoff per game, NE and reference lines (paper Fig. 19/21)
    last_game.png        trajectories of the last game (paper Fig. 18/20)

Every file is written atomically. Views are regenerated from the checkpoint's contents after
each game (figures once the session is complete), so a crash between the checkpoint and a view
only leaves that view one game behind until the session resumes.
"""

from __future__ import annotations

import io
import math
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from learning.experiments.infra import outdir
from learning.qtable import ACTable, QTable, Table, save_qtable
from sim.core.record import GameRecord
from sim.plotting import finish_axes, new_figure, plot_game, plot_team_game, save_figure
from sim.team.game import TeamRecord
from sim.util import atomic
from sim.util.stats import sample_sd

if TYPE_CHECKING:
    from learning.experiments.online.config import SessionConfig

CHECKPOINT = "checkpoint.npz"
CONFIG_FILE = outdir.SESSION
GAMES_CSV = "games.csv"
QTABLE = outdir.QTABLE
SUMMARY = "summary.json"
PAYOFF_FIGURE = "payoff_per_game.png"
LAST_GAME_FIGURE = "last_game.png"
OWN_FILES = (CHECKPOINT, CONFIG_FILE, GAMES_CSV, QTABLE, SUMMARY, PAYOFF_FIGURE, LAST_GAME_FIGURE)
"""The files an invader's session writes."""
GUARD_TABLE = outdir.GUARD_TABLE
SESSION_FILES = (*OWN_FILES, GUARD_TABLE)
"""Every file a session may write (and the only ones it ever replaces or cleans up after)."""

GAME_COLUMNS = (
    "game",
    "payoff",
    "outcome",
    "phase",
    "duration_s",
    "steps",
    "epoch",
    "alpha",
    "gamma",
    "epsilon",
    "invader_x0",
    "invader_y0",
    "invader_phi0",
    "guard_x0",
    "guard_y0",
    "guard_phi0",
    "wall_s",
    "wall_end_utc",
)
"""Columns of ``games.csv`` of an FQL session: game number (1-based), payoff [units], outcome,
the schedule's phase (``learn``; fine-tuning also ``probe`` and ``frozen``), game time [s],
control steps, epoch ``j`` and factors of eq. (13), the jittered start poses [units, rad];
``wall*`` columns are wall-clock figures and the only ones that differ between reruns. An
actor-critic session has its own factors instead (:func:`game_columns`)."""
FACTOR_COLUMNS = {
    "fql": ("alpha", "gamma", "epsilon"),
    "facl": ("actor_rate", "critic_rate", "sigma"),
}
"""Each learner's factors in ``games.csv``: the field names of its factors (``StepFactors``,
``ACFactors``)."""


def game_columns(learner: str, team: bool = False, learn: str = "invader") -> tuple[str, ...]:
    """The columns of ``games.csv`` for ``learner``: :data:`GAME_COLUMNS` with its factors.

    A team session (``team``) has ``reached`` (how many invaders reached) after ``outcome``
    (every invader's, space-separated); its payoff is the team payoff and its start columns
    are ``I_0``'s and ``G_0``'s. The factors are the learning side's: the guard's when only
    it learns (``learn="guard"``); with both sides learning the invader's, then the guard's
    as ``guard_alpha``, ... (``guard_actor_rate``, ...).
    """
    fql = FACTOR_COLUMNS["fql"]
    at = GAME_COLUMNS.index(fql[0])
    factors = FACTOR_COLUMNS[learner]
    if learn == "both":
        factors = (*factors, *(f"guard_{name}" for name in factors))
    columns = (*GAME_COLUMNS[:at], *factors, *GAME_COLUMNS[at + len(fql) :])
    if team:
        k = columns.index("outcome") + 1
        columns = (*columns[:k], "reached", *columns[k:])
    return columns


LAST_N = 20
"""Games the final level is taken over (paper 7.2: last 20 games) [-]."""
LEVEL_WINDOW = 10
"""Moving-average window of ``games_to_final_level`` [games]."""
LEVEL_TOLERANCE = 0.2
"""How close the moving average must stay to the final level [units]."""


def remove_stale_temp_files(out: Path) -> list[Path]:
    """Delete temp files an interrupted atomic write of one of :data:`OWN_FILES` left behind."""
    return atomic.remove_temp_files(out, OWN_FILES)


def write_views(
    out: Path,
    config: SessionConfig,
    tables: tuple[np.ndarray, ...],
    log: list[dict[str, Any]],
    wall_s: float,
    ne_payoff: float,
    reference_level: float | None,
    guard: tuple[np.ndarray, ...] | None = None,
) -> dict[str, Any]:
    """Rewrite ``games.csv``, ``qtable.npz``, ``guard.npz``, ``summary.json``; return the summary.

    ``tables`` is what the invader learns: ``(q,)``, or ``(actor, critic)`` for the actor-critic
    (``()`` when it does not learn: no ``qtable.npz``); ``guard`` what a learning guard learns.
    """
    text = games_csv_text(log, config.learner, config.teams != "1v1", config.learn)
    atomic.write_text(out / GAMES_CSV, text)
    meta = {
        "trained_by": "territory online",
        "session": config.to_dict(),
        "games": len(log),
        "guard": config.guard,
        "backend": config.backend,
        "seed": config.seed,
        "qtable_init": config.qtable_init,
        "qtable_init_sha256": config.qtable_init_sha256,
        "last_payoff": log[-1]["payoff"] if log else None,
    }
    files = [CHECKPOINT, CONFIG_FILE, GAMES_CSV, QTABLE, PAYOFF_FIGURE, LAST_GAME_FIGURE]
    if config.learns_invader:
        save_qtable(out / QTABLE, _table(tables, config.learner, config.fql, config.facl, meta))
    else:
        files.remove(QTABLE)
    if guard is not None:
        gmeta = {**meta, "role": "guard", "frame": config.frame}
        gmeta["qtable_init"] = config.guard_qtable_init
        gmeta["qtable_init_sha256"] = config.guard_qtable_init_sha256
        table = _table(guard, config.learner, config.guard_fql, config.guard_facl, gmeta)
        save_qtable(out / GUARD_TABLE, table)
        files.insert(files.index(PAYOFF_FIGURE), GUARD_TABLE)
    summary = session_summary(config, log, wall_s, ne_payoff, reference_level)
    summary["files"] = {name: str(out / name) for name in files}
    atomic.write_json(out / SUMMARY, summary)
    return summary


def _table(tables: tuple[np.ndarray, ...], learner: str, fql, facl, meta: dict) -> Table:
    # One side's tables, copied, as a table file's object.
    if learner == "facl":
        actor, critic = (a.copy() for a in tables)
        return ACTable(actor, critic, facl, meta=meta)
    return QTable(tables[0].copy(), defuzz=fql.defuzz, meta=meta)


def games_csv_text(
    log: list[dict[str, Any]], learner: str = "fql", team: bool = False, learn: str = "invader"
) -> str:
    """The log as CSV: :func:`game_columns`, floats in shortest round-trip form (exact)."""
    return rows_csv_text(log, game_columns(learner, team, learn))


def rows_csv_text(rows: list[dict[str, Any]], columns: tuple[str, ...]) -> str:
    """Rows as CSV: floats in shortest round-trip form (exact), ``None`` as an empty field."""
    buf = io.StringIO()
    buf.write(",".join(columns) + "\n")
    for row in rows:
        buf.write(",".join(_cell(row[c]) for c in columns) + "\n")
    return buf.getvalue()


def _cell(value: Any) -> str:
    if value is None:
        return ""
    return repr(value) if isinstance(value, float) else str(value)


def session_summary(
    config: SessionConfig,
    log: list[dict[str, Any]],
    wall_s: float,
    ne_payoff: float,
    reference_level: float | None = None,
) -> dict[str, Any]:
    """Headline numbers: the final level (paper 7.2), reach streaks, games to the level.

    ``last_mean``/``last_std`` are over the last :data:`LAST_N` games (all if fewer; std with
    ``ddof = 1``). ``reached_streak_at_end`` is the run of consecutive reached games ending
    with the last one. ``games_to_final_level`` is the first game from which the moving
    average over :data:`LEVEL_WINDOW` games stays within :data:`LEVEL_TOLERANCE` of
    ``last_mean`` (how fast a warm start settles compared with a zero start).

    A session with a learning guard also says who learned (``learn``: ``guard`` or ``both``),
    the fixed invader (``invader``, when only the guard learns), the guard's ``frame`` and its
    warm start, and what the ``ne_payoff`` line is (``benchmark``): the optimal guard against
    the fixed invader, or the NE invader against the optimal guard. The payoff is still the
    invader's; the guard maximises it.
    """
    payoffs = np.array([row["payoff"] for row in log], dtype=np.float64)
    team = config.teams != "1v1"
    n = int(config.teams.split("v")[0])
    # A team game counts as reached when every invader reached.
    reached = [row["reached"] == n if team else row["outcome"] == "reached" for row in log]
    tail = payoffs[-LAST_N:]
    last_mean = float(tail.mean()) if tail.size else math.nan
    extra = {}
    if team:
        counts = [row["reached"] for row in log]
        extra = {"teams": config.teams, "reached_mean": float(np.mean(counts)) if counts else 0.0}
    if config.learns_guard:
        extra = {
            "learn": config.learn,
            **({"invader": config.invader} if config.learn == "guard" else {}),
            "frame": config.frame,
            "guard_qtable_init": config.guard_qtable_init,
            "guard_qtable_init_sha256": config.guard_qtable_init_sha256,
            "benchmark": benchmark_words(config),
        }
    return {
        **extra,
        "guard": "learning" if config.learns_guard else config.guard,
        "backend": config.backend,
        "learner": config.learner,
        "schedule": config.schedule,
        "seed": config.seed,
        "games": config.games,
        "games_played": len(log),
        "complete": len(log) == config.games,
        "last_n": int(tail.size),
        "last_mean": last_mean,
        "last_std": sample_sd(tail),
        "mean_all": float(payoffs.mean()) if payoffs.size else math.nan,
        "first_payoff": float(payoffs[0]) if payoffs.size else math.nan,
        "reached": int(sum(reached)),
        "reached_streak_at_end": _streak_at_end(reached),
        "longest_reached_streak": _longest_streak(reached),
        "games_to_final_level": games_to_level(payoffs, last_mean),
        "learning_games": int(sum(row.get("phase", "learn") == "learn" for row in log)),
        "frozen_at_game": _frozen_at(log),
        "level_window": LEVEL_WINDOW,
        "level_tolerance": LEVEL_TOLERANCE,
        "ne_payoff": float(ne_payoff),
        "reference_level": None if reference_level is None else float(reference_level),
        "qtable_init": config.qtable_init,
        "qtable_init_sha256": config.qtable_init_sha256,
        "wall_s": float(wall_s),
    }


def _frozen_at(log: list[dict[str, Any]]) -> int | None:
    # The game (numbered from 1) from which the fine-tuning schedule played the table frozen
    # for good: after its probe games reached, or after a learning window did worse.
    return next((k + 1 for k, row in enumerate(log) if row.get("phase") == "frozen"), None)


def _streak_at_end(flags: list[bool]) -> int:
    n = 0
    for flag in reversed(flags):
        if not flag:
            break
        n += 1
    return n


def _longest_streak(flags: list[bool]) -> int:
    best = run = 0
    for flag in flags:
        run = run + 1 if flag else 0
        best = max(best, run)
    return best


def games_to_level(
    payoffs: np.ndarray,
    level: float,
    window: int = LEVEL_WINDOW,
    tolerance: float = LEVEL_TOLERANCE,
) -> int | None:
    """Games until the ``window``-game moving average stays within ``tolerance`` of ``level``.

    ``None`` if it never settles there (or there are no games, or ``level`` is not finite).
    """
    if payoffs.size == 0 or not math.isfinite(level):
        return None
    w = min(window, payoffs.size)
    moving = np.convolve(payoffs, np.ones(w) / w, mode="valid")  # moving[i] ends at game i + w
    outside = np.flatnonzero(np.abs(moving - level) > tolerance)
    first = 0 if outside.size == 0 else int(outside[-1]) + 1
    return first + w if first < moving.size else None


def write_figures(
    out: Path,
    config: SessionConfig,
    log: list[dict[str, Any]],
    last_game: GameRecord | TeamRecord | None,
    ne_payoff: float,
    reference_level: float | None,
) -> None:
    """Write ``payoff_per_game.png`` and ``last_game.png`` (nothing before the first game)."""
    if not log or last_game is None:
        return
    plot_payoff_per_game(out / PAYOFF_FIGURE, config, log, ne_payoff, reference_level)
    plot = plot_team_game if isinstance(last_game, TeamRecord) else plot_game
    plot(
        last_game,
        config.game,
        out / LAST_GAME_FIGURE,
        title=f"Online game {len(log)} of {config.games} {_opponents(config)} ({config.backend})",
    )


def benchmark_words(config: SessionConfig) -> str:
    """What the session's benchmark line is, in words (``NE invader`` for an invader learning)."""
    if config.learn == "guard":
        return f"optimal guard vs the {config.invader} invader"
    if config.learn == "both":
        return "NE invader vs the optimal guard"
    return "NE invader"


def _opponents(config: SessionConfig) -> str:
    # Who played, for the last game's title.
    if config.learn == "guard":
        return f"learning guard vs {config.invader} invader"
    if config.learn == "both":
        return "learning invader vs learning guard"
    return f"vs {config.guard} guard"


def draw_benchmarks(
    ax, ne_payoff: float | None, reference_level: float | None, label: str = "NE invader"
) -> None:
    """Horizontal lines: the benchmark's payoff (``label``), the frozen table's level, the rim."""
    if ne_payoff is not None:
        ax.axhline(ne_payoff, color="k", ls="--", lw=1.2, label=f"{label} ({ne_payoff:.3f})")
    if reference_level is not None:
        ax.axhline(
            reference_level,
            color="tab:purple",
            ls="-.",
            lw=1.2,
            label=f"sim-trained table, frozen, same backend ({reference_level:.3f})",
        )
    ax.axhline(2.0, color="tab:green", ls=":", lw=1.0, label="territory reached (2)")


_OUTCOME_COLOURS = {"reached": "tab:green", "captured": "tab:blue", "timeout": "tab:gray"}


def plot_payoff_per_game(
    path: Path,
    config: SessionConfig,
    log: list[dict[str, Any]],
    ne_payoff: float,
    reference_level: float | None,
) -> None:
    """Payoff of every game, coloured by outcome, with the benchmark lines (paper Fig. 19/21)."""
    games = np.array([row["game"] for row in log])
    payoffs = np.array([row["payoff"] for row in log])
    fig = new_figure(7.0, 4.5, constrained=False)
    ax = fig.add_subplot()
    who = "FQL" if config.learner == "fql" else "actor-critic"
    side = {"invader": "invader", "guard": "guard", "both": "invader and guard"}[config.learn]
    ax.plot(games, payoffs, color="tab:red", lw=1.0, alpha=0.6, label=f"{who} {side}, learning")
    for outcome, colour in _OUTCOME_COLOURS.items():
        sel = np.array([row["outcome"] == outcome for row in log])
        if sel.any():
            ax.plot(games[sel], payoffs[sel], "o", ms=4, color=colour, label=outcome)
    draw_benchmarks(ax, ne_payoff, reference_level, benchmark_words(config))
    tail = payoffs[-LAST_N:]
    title = (
        f"Online learning {session_words(config)}; "
        f"last {tail.size}: {tail.mean():.2f} +- {sample_sd(tail):.2f}"
    )
    ax.set_xlim(0.5, max(config.games, len(log)) + 0.5)
    finish_axes(ax, "game", "payoff [units]", title, legend_size=8)
    save_figure(fig, path)


def session_words(config: SessionConfig) -> str:
    """``vs GUARD guard (BACKEND, START, SCHEDULE schedule)``, for figure titles."""
    start = "zero table" if config.qtable_init is None else "from a table"
    if config.learns_guard:
        gstart = "fresh" if config.guard_qtable_init is None else "from a table"
        if config.learn == "guard":
            return (
                f"of the guard vs the {config.invader} invader ({config.backend}, {gstart}, "
                f"{config.frame} frame)"
            )
        return (
            f"of invader and guard ({config.backend}, invader {start}, guard {gstart}, "
            f"{config.frame} frame)"
        )
    if config.teams != "1v1":
        return (
            f"{config.teams}, one shared table, vs {config.guard} guard team "
            f"({config.backend}, {start}, {config.schedule} schedule)"
        )
    return f"vs {config.guard} guard ({config.backend}, {start}, {config.schedule} schedule)"
