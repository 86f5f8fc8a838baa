"""Frozen-table evaluation: a Q-table played greedily for N games on any backend (paper 7.1).

This is the sim-to-real test: a table trained on the kinematic model, played without learning
on the physics robots (or on the kinematic model itself, for the comparison). Each game starts
from the same test poses; on the physics backend the lab-like start jitter and tracker noise
make the games differ, as the paper's ten lab games did.
"""

from __future__ import annotations

import importlib
import io
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from functools import partial
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from learning.experiments.infra import outdir
from learning.experiments.infra.outdir import claim
from learning.qtable import QTable, Table
from learning.train.pool import default_workers, run_tasks
from sim.core.backend import Backend
from sim.core.config import DEFAULT_GUARD_START, DEFAULT_INVADER_START, GameConfig
from sim.core.game import game_streams, play_game
from sim.core.policies import FIXED_INVADERS, GUARDS, FixedInvader, Guard
from sim.core.record import GameRecord
from sim.core.rules import check_starts
from sim.registry import make_backend
from sim.util import atomic
from sim.util.limits import MAX_GAMES
from sim.util.stats import sample_sd
from sim.util.validate import ConfigError, check_choice, check_int

if TYPE_CHECKING:
    from sim.physics import PhysicsParams


@dataclass
class Evaluation:
    """The games of one evaluation."""

    backend: str
    guard: str
    records: list[GameRecord]
    seed: int
    """Entropy of the root seed sequence (the ``--seed`` given)."""

    @property
    def payoffs(self) -> np.ndarray:
        """Payoff of each game [units]."""
        return np.array([r.payoff for r in self.records])

    def summary(self) -> dict[str, Any]:
        """Mean, std, every payoff and outcome (JSON-ready)."""
        p = self.payoffs
        outcomes = [r.outcome for r in self.records]
        return {
            "backend": self.backend,
            "guard": self.guard,
            "games": len(self.records),
            "seed": self.seed,
            "mean": float(p.mean()),
            "std": sample_sd(p),
            "payoffs": [float(v) for v in p],
            "outcomes": outcomes,
            "reached": int(sum(o == "reached" for o in outcomes)),
            "durations_s": [float(r.duration_s) for r in self.records],
        }


def evaluate_table(
    table: Table | str,
    guard: str,
    backend: str = "kinematic",
    games: int = 10,
    seed: int | np.random.SeedSequence = 0,
    params: PhysicsParams | None = None,
    config: GameConfig | None = None,
    invader_start: tuple[float, ...] = DEFAULT_INVADER_START,
    guard_start: tuple[float, ...] = DEFAULT_GUARD_START,
    progress: Callable[[int, int], None] | None = None,
    world: Callable[[np.random.Generator], Backend] | None = None,
    workers: int = 1,
    guard_table: Table | None = None,
) -> Evaluation:
    """Play ``table`` greedily ``games`` times against ``guard`` on ``backend``.

    ``table`` is a Q-table or the name of a fixed invader (``ne``, the benchmark, or
    ``straight``), for the benchmark's level on the same setup.

    ``params`` is a :class:`sim.physics.PhysicsParams` for the physics backend; ``world``,
    if given, builds the backend from a world generator instead (e.g. an online session's
    jittered setup). Starts are ``(x, y)`` or ``(x, y, heading)`` [units, rad]. Game ``k``
    draws from its own two streams, spawned from child ``k`` of ``seed`` (an int or a
    ``SeedSequence``): the invader's tie-breaking and the world (start jitter, tracker
    noise). So a game does not depend on the games before it, and ``workers`` processes
    (:mod:`learning.train.pool`; each builds its world once) give the very games one process
    does. ``world`` needs ``workers=1`` (a builder function does not cross into other processes).
    ``guard_table`` (with ``guard="table"``) plays a learned guard greedily; its ties are
    broken by the invader's stream.
    """
    if guard_table is None or guard != "table":
        check_choice("guard", guard, GUARDS)
    if isinstance(table, str) and table not in FIXED_INVADERS:
        raise ConfigError(
            f"invader: must be a Q-table or one of {', '.join(FIXED_INVADERS)}, got {table!r}"
        )
    check_int("games", games, 1, MAX_GAMES)
    check_int("workers", workers, 1)
    if world is not None and workers != 1:
        raise ConfigError("workers: a world builder plays in this process only (workers=1)")
    config = config or GameConfig()
    root = seed if isinstance(seed, np.random.SeedSequence) else np.random.SeedSequence(seed)
    check_starts(config, invader_start, guard_start)
    # A game or two on the model play faster in plain Python than numba loads (the same
    # numbers): the policies are compiled only when the games amortise that load.
    compiled = backend != "kinematic" or games > PLAIN_GAMES
    plan = _Plan(
        table,
        guard,
        backend,
        params,
        config,
        invader_start,
        guard_start,
        root,
        guard_table,
        compiled,
    )
    n = default_workers(games, workers)
    if n == 1:
        name, records = plan.play(range(games), world, progress)
        return Evaluation(name, guard, records, root.entropy)
    chunks = [range(k, games, n) for k in range(n)]
    by_game: dict[int, GameRecord] = {}
    name = backend
    # Matplotlib loads while the workers play: write_evaluation needs it next.
    load_plotting = partial(importlib.import_module, "sim.plotting")
    for i, (played_on, records) in run_tasks(
        plan.play, chunks, n, short=True, meanwhile=load_plotting
    ):
        name = played_on
        by_game.update(zip(chunks[i], records, strict=True))
        if progress is not None:
            progress(len(by_game), games)
    return Evaluation(name, guard, [by_game[k] for k in range(games)], root.entropy)


PLAIN_GAMES = 2
"""Evaluations on the kinematic model of at most this many games play in plain Python: a
game there takes about 0.2 s, loading the compiled policies about 0.5 s (measured here)."""


@dataclass(frozen=True)
class _Plan:
    """The games of one evaluation, playable in any process (everything in it pickles)."""

    table: Table | str
    guard: str
    backend: str
    params: PhysicsParams | None
    config: GameConfig
    invader_start: tuple[float, ...]
    guard_start: tuple[float, ...]
    root: np.random.SeedSequence
    guard_table: Table | None = None
    compiled: bool = True
    """Whether the fixed policies and a table's invader run compiled (else plain Python)."""

    def play(
        self,
        games: Sequence[int],
        world: Callable[[np.random.Generator], Backend] | None = None,
        progress: Callable[[int, int], None] | None = None,
    ) -> tuple[str, list[GameRecord]]:
        """Play the games numbered ``games`` in one world; ``(backend name, records)``."""
        config = self.config
        i0, g0 = check_starts(config, self.invader_start, self.guard_start)
        records: list[GameRecord] = []
        env: Backend | None = None
        try:
            for k in games:
                invader_rng, world_rng = game_streams(self.root, k)
                if env is None:
                    env = world(world_rng) if world is not None else self._backend(world_rng)
                else:
                    env.use_rng(world_rng)
                if isinstance(self.table, str):
                    invader = FixedInvader(config, self.table, compiled=self.compiled)
                else:
                    invader = self.table.greedy_invader(config, invader_rng, self.compiled)
                if self.guard_table is not None:
                    guard = self.guard_table.greedy_guard(config, invader_rng)
                else:
                    guard = Guard(config, self.guard, compiled=self.compiled)
                records.append(play_game(env, invader, guard, i0, g0))
                if progress is not None:
                    progress(len(records), len(games))
        finally:
            if env is not None:
                env.close()
        return (env.name if env is not None else self.backend), records

    def _backend(self, rng: np.random.Generator) -> Backend:
        return make_backend(self.backend, self.config, rng=rng, params=self.params)


MARKER = outdir.EVALUATION
"""What marks a directory as holding an evaluation."""


def check_evaluation_out(out: Path, force: bool) -> None:
    """Refuse ``out`` before any game is played, with a :class:`ConfigError` naming ``--out``.

    Refused: a run of another kind, or (without ``force``) an earlier evaluation it would
    replace.
    """
    claim(Path(out), MARKER)
    if not force and (Path(out) / MARKER).is_file():
        raise ConfigError(
            f"--out: {out} already holds an evaluation; choose another directory or pass "
            "--force to replace it"
        )


def write_evaluation(
    evaluation: Evaluation, out: Path, config: GameConfig | None = None, title: str = ""
) -> dict[str, Any]:
    """Write ``games.csv``, ``trajectories.png`` (all games overlaid) and ``summary.json``.

    A directory holding a run of another kind is refused; the files are written beside ``out``
    and moved in together (:func:`sim.util.atomic.staged_dir`), the summary last.
    """
    claim(Path(out), MARKER)
    with atomic.staged_dir(out) as stage:
        return _write_evaluation(evaluation, Path(out), stage, config, title)


def _write_evaluation(
    evaluation: Evaluation, out: Path, stage: Path, config: GameConfig | None, title: str
) -> dict[str, Any]:
    from sim.plotting import plot_games  # matplotlib: only when a figure is drawn

    config = config or GameConfig()
    summary = evaluation.summary()
    buf = io.StringIO()
    buf.write("game,payoff,outcome,duration_s,steps\n")
    for k, r in enumerate(evaluation.records):
        # Games numbered from 1, as in an online session's games.csv.
        buf.write(f"{k + 1},{r.payoff:.17g},{r.outcome},{r.duration_s:.2f},{r.steps}\n")
    files = {
        "games": str(out / "games.csv"),
        "trajectories": str(out / "trajectories.png"),
        "summary": str(out / "summary.json"),
    }
    atomic.write_text(stage / "games.csv", buf.getvalue())
    plot_games(
        evaluation.records,
        config,
        stage / "trajectories.png",
        title=title or f"FQL invader vs {evaluation.guard} guard, {evaluation.backend} backend",
    )
    summary["files"] = files
    atomic.write_json(stage / MARKER, {"kind": "evaluation", "backend": evaluation.backend})
    atomic.write_json(stage / "summary.json", summary)
    return summary


SIM_TO_REAL_SETUPS = ("kinematic", "physics", "physics-uncalibrated")
"""The backends a sim-trained table is tested on (paper 7.1): the model it was trained on,
the robots with the calibrated drive, the robots with the uncalibrated drive (s = 1)."""


def sim_to_real(
    tables: dict[str, QTable],
    games: int = 10,
    seed: int = 0,
    out: Path | None = None,
    progress: Callable[[str], None] | None = None,
) -> dict[str, dict[str, Any]]:
    """Evaluate each guard's table on every :data:`SIM_TO_REAL_SETUPS` backend.

    Returns ``{"SETUP-GUARD": summary}``; with ``out`` each evaluation is also written to
    ``out/SETUP-GUARD/``.
    """
    from sim.physics import UNCALIBRATED_WHEEL_SEPARATION, PhysicsParams

    setups = {
        "kinematic": ("kinematic", None),
        "physics": ("physics", PhysicsParams()),
        "physics-uncalibrated": (
            "physics",
            PhysicsParams(wheel_separation=UNCALIBRATED_WHEEL_SEPARATION),
        ),
    }
    results = {}
    for guard, table in tables.items():
        for name in SIM_TO_REAL_SETUPS:
            backend, params = setups[name]
            key = f"{name}-{guard}"
            if progress is not None:
                progress(key)
            ev = evaluate_table(table, guard, backend, games, seed, params)
            results[key] = write_evaluation(ev, out / key) if out is not None else ev.summary()
    return results
