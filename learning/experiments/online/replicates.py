"""Replicate online sessions: one setup played as N independent sessions, and their aggregate.

An online session is a random draw (its exploration, the start jitter, the tracker noise), so a
statement about online learning rests on several sessions. :func:`run_replicates` plays
``replicates`` sessions of one
:class:`~learning.experiments.online.config.SessionConfig`, each with its own seed, on local
worker processes (:mod:`learning.train.pool`), each in its own subdirectory with every
guarantee of a single session (checkpoint after every game, exact resume),
and writes the aggregate beside them::

    replicates.json      the setup: the session config (its seed is the root), N, the seeds
    session-00/ ...      one complete session directory per replicate (online.session)
    sessions.csv         one row per session: seed, last-20 level, reach counts and streaks
    summary.json         the level's mean over the sessions with its 95 % interval, reach
                         counts, streaks, games to the final level, every session's numbers
    payoff_per_game.png  every session's payoff curve, their mean and its 95 % band

Seeds: replicate ``r`` plays the session of seed ``replicate_seeds(seed, N)[r]``, a 63-bit
integer drawn from child ``r`` of ``SeedSequence(seed)``: each session can be replayed alone
with ``territory online --seed``. The sessions do not depend on how many workers play them.

``resume=True`` continues every unfinished session (those with a checkpoint resume from it,
those without start) and leaves the finished ones as they are.
"""

from __future__ import annotations

import json
import math
import os
from collections.abc import Callable
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np

from learning.experiments.infra.executor import check_executor, executor_session, run_units
from learning.experiments.online.config import SessionConfig
from learning.experiments.online.outputs import (
    CHECKPOINT,
    LAST_N,
    SESSION_FILES,
    benchmark_words,
    draw_benchmarks,
    rows_csv_text,
    session_words,
)
from learning.experiments.online.session import run_session
from sim.util import atomic
from sim.util.limits import MAX_REPLICATES
from sim.util.stats import format_interval, mean_interval
from sim.util.validate import ConfigError, brief_differences, check_int, difference_lines

MARKER = "replicates.json"
SESSIONS_CSV = "sessions.csv"
SUMMARY = "summary.json"
FIGURE = "payoff_per_game.png"
FORMAT = "territory-online-replicates"
"""Most sessions one aggregate holds [-]."""

SESSION_COLUMNS = (
    "replicate",
    "seed",
    "games_played",
    "last_mean",
    "last_std",
    "reached",
    "reached_streak_at_end",
    "longest_reached_streak",
    "games_to_final_level",
    "learning_games",
    "frozen_at_game",
)
"""Columns of ``sessions.csv``: replicate number, its seed, games played, the mean and sample
std of its last :data:`learning.experiments.online.outputs.LAST_N` payoffs [units], games
reached, the reach streak at the end and the longest, the games to its final level, the games
it learned in, and the game from which the fine-tuning schedule froze the table (empty:
never)."""


def replicate_seeds(seed: int, replicates: int) -> list[int]:
    """Seeds of the replicate sessions, from the children of ``SeedSequence(seed)`` (63 bits)."""
    children = np.random.SeedSequence(seed).spawn(replicates)
    return [int(c.generate_state(1, np.uint64)[0] >> np.uint64(1)) for c in children]


def session_dir(out: Path, replicate: int) -> Path:
    """Directory of replicate ``replicate`` inside the aggregate ``out``."""
    return out / f"session-{replicate:02d}"


@dataclass
class ReplicatesResult:
    """The aggregate as it stands."""

    config: SessionConfig
    """The setup; its ``seed`` is the root of the replicates' seeds."""
    seeds: list[int]
    summaries: list[dict[str, Any]]
    """Every session's ``summary.json``
    (``learning.experiments.online.outputs.session_summary``)."""
    payoffs: list[np.ndarray]
    """Every session's payoff per game [units]."""
    summary: dict[str, Any]
    """The contents of the aggregate's ``summary.json``."""
    out: Path


Progress = Callable[[int, int], None]
"""``progress(games_played, games_in_all)`` over every session of the aggregate."""


def run_replicates(
    config: SessionConfig,
    replicates: int,
    out: str | os.PathLike[str],
    resume: bool = False,
    workers: int | None = None,
    progress: Progress | None = None,
    reference_level: float | None = None,
    executor: str = "process",
    address: str | None = None,
) -> ReplicatesResult:
    """Play (or, with ``resume``, continue) ``replicates`` sessions of ``config`` into ``out``.

    A new aggregate refuses a directory holding one (or a single session's files); ``resume``
    refuses a directory without one and one made with other settings, naming what differs
    (all as :class:`ConfigError`, before anything runs). The sessions run on ``executor``
    (:mod:`learning.experiments.infra.executor`; ``workers`` at once, default all cores; ``address``
    a Ray cluster) and write their own directories, so on a cluster ``out`` must be on a file
    system every node shares. ``reference_level``: the sim-trained table's level on the same
    setup [units], drawn in every figure.
    """
    batch = ReplicateSet(config, replicates, Path(out), reference_level)
    check_executor(executor, address)
    batch.check(resume)
    with executor_session(executor, workers, address):
        batch.out.mkdir(parents=True, exist_ok=True)
        return _run_batch(batch, resume, workers, progress, executor)


def _run_batch(
    batch: ReplicateSet,
    resume: bool,
    workers: int | None,
    progress: Progress | None,
    executor: str,
) -> ReplicatesResult:
    config = batch.config
    with atomic.exclusive_dir(batch.out, "replicate sessions"):
        batch.check(resume)  # again, now that no other process can start here
        batch.start()
        tasks = batch.tasks()
        counters = game_counters(len(tasks))
        total = config.games * len(tasks)
        if progress is not None:
            progress(0, total)
        results = {}
        units = run_units(
            play_session,
            tasks,
            executor,
            workers,
            lost="; finished sessions are kept, and a session resumes from its last game: "
            "run again with --resume",
            initializer=share_counters,
            initargs=(counters,),
        )
        for i, result in units:
            results[tasks[i].replicate] = result
            counters[tasks[i].slot] = len(result["payoffs"])
            if progress is not None:
                progress(int(sum(counters)), total)
        return batch.finish(results)


@dataclass(frozen=True)
class SessionTask:
    """One replicate session, ready for a worker process."""

    config: SessionConfig
    out: str
    replicate: int
    reference_level: float | None
    slot: int = 0
    """Its entry in the shared game counters (:func:`game_counters`)."""
    figures: bool = True
    """Whether the session draws its own figures (its set's figure draws every session)."""


@dataclass(frozen=True)
class ReplicateSet:
    """One aggregate of replicate sessions: its checks, its tasks, its summary and files.

    :func:`run_replicates` plays one; ``territory reproduce`` plays several in one pool.
    """

    config: SessionConfig
    replicates: int
    out: Path
    reference_level: float | None = None

    def __post_init__(self) -> None:
        n = self.replicates
        check_int("replicates", n, 1, MAX_REPLICATES)

    @property
    def seeds(self) -> list[int]:
        return replicate_seeds(self.config.seed, self.replicates)

    def marker(self) -> dict[str, Any]:
        """What ``replicates.json`` holds (and a resume must match)."""
        return {
            "format": FORMAT,
            "version": 1,
            "replicates": self.replicates,
            "seeds": self.seeds,
            "config": self.config.to_dict(),
        }

    def check(self, resume: bool) -> None:
        """Raise :class:`ConfigError` unless :attr:`out` may receive (or continue) this set."""
        _check_out(self.out, self.marker(), resume)

    def start(self) -> None:
        """Write the marker (the directory exists)."""
        if not (self.out / MARKER).exists():
            atomic.write_json(self.out / MARKER, self.marker())

    def tasks(self, first_slot: int = 0, figures: bool = True) -> list[SessionTask]:
        """One task per replicate (a finished one only reloads its session).

        ``figures=False``: the sessions write no figures of their own (see :func:`run_session`).
        """
        return [
            SessionTask(
                replace(self.config, seed=s),
                str(session_dir(self.out, r)),
                r,
                self.reference_level,
                first_slot + r,
                figures,
            )
            for r, s in enumerate(self.seeds)
        ]

    def finish(self, results: dict[int, dict[str, Any]]) -> ReplicatesResult:
        """Write the aggregate from every replicate's :func:`play_session` result."""
        summaries = [results[r]["summary"] for r in range(self.replicates)]
        payoffs = [np.array(results[r]["payoffs"]) for r in range(self.replicates)]
        summary = aggregate(self.config, self.seeds, summaries, payoffs, self.reference_level)
        out = self.out
        summary["files"] = {
            name: str(out / name) for name in (MARKER, SESSIONS_CSV, SUMMARY, FIGURE)
        }
        summary["sessions_dirs"] = [str(session_dir(out, r)) for r in range(self.replicates)]
        atomic.write_text(out / SESSIONS_CSV, sessions_csv_text(summary["sessions"]))
        plot_replicates(out / FIGURE, self.config, payoffs, summary, self.reference_level)
        atomic.write_json(out / SUMMARY, summary)
        return ReplicatesResult(self.config, self.seeds, summaries, payoffs, summary, out)


_GAMES_DONE = None  # a worker's view of the shared per-session game counters


def game_counters(n: int):
    """``n`` integers shared with the worker processes: games played by each session."""
    import multiprocessing

    return multiprocessing.get_context("spawn").Array("i", n, lock=False)


def share_counters(counters) -> None:
    """Pool initializer: sessions in this worker report their games into ``counters``."""
    global _GAMES_DONE
    _GAMES_DONE = counters


def play_session(task: SessionTask) -> dict[str, Any]:
    """Play (or resume, or reload if finished) one replicate session: summary and payoffs."""
    out = Path(task.out)

    def count(done: int, total: int, running: float) -> None:
        if _GAMES_DONE is not None:
            _GAMES_DONE[task.slot] = done

    result = run_session(
        task.config,
        out,
        resume=(out / CHECKPOINT).is_file(),
        progress=count,
        reference_level=task.reference_level,
        figures=task.figures,
    )
    return {"summary": result.summary, "payoffs": [float(p) for p in result.payoffs]}


def _check_out(out: Path, marker: dict[str, Any], resume: bool) -> None:
    if out.exists() and not out.is_dir():
        raise ConfigError(f"--out: {out} exists and is not a directory")
    path = out / MARKER
    if path.is_file():
        try:
            stored = json.loads(path.read_text())
        except ValueError:
            raise ConfigError(f"--out: {path} is unreadable; choose another directory") from None
        if not isinstance(stored, dict) or stored.get("format") != FORMAT:
            raise ConfigError(f"--out: {path} is not a replicate-sessions file of this tool")
        differences = difference_lines(stored, marker)
        if differences:
            shown = brief_differences(differences)
            if resume:
                raise ConfigError(
                    f"--resume: {out} holds replicate sessions with other settings ({shown}); "
                    "resume with the original settings or choose another directory"
                )
            raise ConfigError(
                f"--out: {out} already holds replicate sessions, with other settings ({shown}); "
                "choose another directory"
            )
        if not resume:
            raise ConfigError(
                f"--out: {out} already holds {marker['replicates']} replicate sessions; continue "
                "them with --resume or choose another directory"
            )
        return
    if resume:
        raise ConfigError(
            f"--resume: nothing to resume, {out} holds no replicate sessions ({MARKER}); "
            "start them without --resume"
        )
    if out.is_dir():
        present = [name for name in SESSION_FILES if (out / name).exists()]
        if present:
            raise ConfigError(
                f"--out: {out} holds a single online session ({', '.join(present)}); "
                "choose another directory"
            )
        if any(p.name.startswith("session-") for p in out.iterdir()):
            raise ConfigError(f"--out: {out} holds session directories but no {MARKER}")


# -- the aggregate ---------------------------------------------------------------------------


def aggregate(
    config: SessionConfig,
    seeds: list[int],
    summaries: list[dict[str, Any]],
    payoffs: list[np.ndarray],
    reference_level: float | None = None,
) -> dict[str, Any]:
    """The aggregate's summary: the level over sessions with its 95 % interval, and more.

    ``level`` is over the sessions' last-:data:`LAST_N` means (the session is the unit: games
    within a session are not independent draws). Reach figures count games over all sessions
    and give the streaks per session.
    """
    rows = []
    for r, (seed, s) in enumerate(zip(seeds, summaries, strict=True)):
        rows.append({"replicate": r, "seed": seed, **{k: s[k] for k in SESSION_COLUMNS[2:]}})
    level = mean_interval(row["last_mean"] for row in rows)
    settled = [row["games_to_final_level"] for row in rows]
    games = sum(len(p) for p in payoffs)
    sides = {}
    if config.learns_guard:  # who learned, and what the benchmark line is
        sides = {"learn": config.learn, "frame": config.frame, "benchmark": benchmark_words(config)}
        if config.learn == "guard":
            sides["invader"] = config.invader
    return {
        **sides,
        "guard": "learning" if config.learns_guard else config.guard,
        "backend": config.backend,
        "learner": config.learner,
        "schedule": config.schedule,
        "games": config.games,
        "replicates": len(rows),
        "seed": config.seed,
        "qtable_init": config.qtable_init,
        "last_n": min(LAST_N, config.games),
        "level": level,
        "level_text": format_interval(level, 3),
        "reached": int(sum(row["reached"] for row in rows)),
        "reached_of": int(games),
        "reached_streaks_at_end": [row["reached_streak_at_end"] for row in rows],
        "longest_reached_streaks": [row["longest_reached_streak"] for row in rows],
        "sessions_ending_on_a_streak_over_10": int(
            sum(row["reached_streak_at_end"] > 10 for row in rows)
        ),
        "games_to_final_level": settled,
        "frozen_at_game": [row["frozen_at_game"] for row in rows],
        "sessions_frozen": int(sum(row["frozen_at_game"] is not None for row in rows)),
        "games_to_final_level_mean": (
            float(np.mean([g for g in settled if g is not None]))
            if any(g is not None for g in settled)
            else None
        ),
        "ne_payoff": summaries[0]["ne_payoff"] if summaries else None,
        "reference_level": reference_level,
        "sessions": rows,
        "wall_s": float(sum(s["wall_s"] for s in summaries)),
    }


def sessions_csv_text(rows: list[dict[str, Any]]) -> str:
    """``sessions.csv``: :data:`SESSION_COLUMNS`, floats in shortest round-trip form."""
    return rows_csv_text(rows, SESSION_COLUMNS)


def payoff_band(payoffs: list[np.ndarray]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per game over the sessions: mean payoff and its 95 % t interval ``(mean, low, high)``.

    Over the games every session has played; with one session the band is the curve itself.
    """
    n = min(len(p) for p in payoffs)
    stack = np.array([p[:n] for p in payoffs])
    mean = stack.mean(axis=0)
    if len(payoffs) < 2:
        return mean, mean, mean
    from scipy import stats

    half = (
        stats.t.ppf(0.975, len(payoffs) - 1) * stack.std(axis=0, ddof=1) / math.sqrt(len(payoffs))
    )
    return mean, mean - half, mean + half


def plot_replicates(
    path: Path,
    config: SessionConfig,
    payoffs: list[np.ndarray],
    summary: dict[str, Any],
    reference_level: float | None,
    label: str | None = None,
) -> None:
    """Every session's payoff per game (faint), their mean and its 95 % band (Figs. 19/21)."""
    from sim.plotting import finish_axes, new_figure, save_figure

    if label is None:
        label = "FQL invader, learning"
        if config.learns_guard:
            who = "FQL" if config.learner == "fql" else "actor-critic"
            label = f"{who} {'guard' if config.learn == 'guard' else 'invader and guard'}, learning"
    fig = new_figure(7.0, 4.5, constrained=False)
    ax = fig.add_subplot()
    draw_replicates(ax, payoffs, "tab:red", label)
    draw_benchmarks(ax, summary.get("ne_payoff"), reference_level, benchmark_words(config))
    title = (
        f"Online {session_words(config)}\n{len(payoffs)} sessions; last {summary['last_n']} "
        f"games: {summary['level_text']} (mean +- 95 % interval)"
    )
    ax.set_xlim(0.5, config.games + 0.5)
    finish_axes(ax, "game", "payoff [units]", title, fontsize=9, legend_size=8)
    save_figure(fig, path)


def draw_replicates(ax, payoffs: list[np.ndarray], colour: str, label: str) -> np.ndarray:
    """Draw the sessions' curves, their mean and a band on ``ax``; return the mean [units].

    From three sessions up the band is the mean's 95 % t interval; with two it is their
    range (min to max), a t interval on one degree of freedom being 12.7 standard errors
    wide; with one there is no band. Either is cut to the payoffs a game can end on,
    ``[0, sim.plotting.payoff_limit()]``.
    """
    from sim.plotting import payoff_limit

    for p in payoffs:
        ax.plot(np.arange(1, len(p) + 1), p, color=colour, lw=0.5, alpha=0.25)
    mean, low, high = payoff_band(payoffs)
    games = np.arange(1, mean.size + 1)
    n = len(payoffs)
    if n == 2:
        stack = np.array([p[: mean.size] for p in payoffs])
        low, high = stack.min(axis=0), stack.max(axis=0)
        band = "range"
    else:
        band = "95 % band"
    if n >= 2:
        ceiling = payoff_limit()
        ax.fill_between(
            games,
            np.clip(low, 0.0, ceiling),
            np.clip(high, 0.0, ceiling),
            color=colour,
            alpha=0.2,
            lw=0,
        )
    what = f"mean of {n}, {band}" if n >= 2 else "one session"
    ax.plot(games, mean, color=colour, lw=1.8, label=f"{label}: {what}")
    return mean


__all__ = [
    "ReplicateSet",
    "ReplicatesResult",
    "SessionTask",
    "aggregate",
    "game_counters",
    "payoff_band",
    "play_session",
    "plot_replicates",
    "replicate_seeds",
    "run_replicates",
    "session_dir",
    "share_counters",
]
