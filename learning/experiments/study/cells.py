"""Running one cell of a study, anywhere: in this process, a pool worker or a Ray worker.

A cell is self-contained (:class:`CellTask`: its keys, seeds, measurement and, for a frozen
evaluation or a warm start, the Q-table's array), so a worker on another machine needs no file
from the driver. It returns one row per game (:data:`ROW_FIELDS`), or the reason it failed;
the driver stores rows as each cell finishes.

- **frozen**: :func:`learning.experiments.judge.evaluate.evaluate_table` plays the table
  greedily (paper 7.1) on the same backend an online session uses
  (:func:`learning.experiments.online.session.session_backend`:
  the physics robots, or the kinematic model with the same start jitter). Without a traction
  drop the cell is exactly ``territory evaluate --seed SEED`` on that setup.
- **online**: :func:`learning.experiments.online.session.run_session` from a zero table
  (paper 7.2) or, with ``warm_start``, from the table; its session directory is a temporary
  one, dropped after.
- **traction drop** at game ``G``: games ``1 .. G-1`` on ``floor_friction``, games
  ``G .. N`` on ``drop_friction``. A frozen cell runs two evaluations (seeds ``seed`` and
  ``drop_seed``). An online cell chains two sessions: the second starts from the first's
  final Q-table (its ``qtable.npz``) and continues the learning-factor schedule
  (``first_epoch = G - 1``), so only the generators restart (from ``drop_seed``).

Every game is checked while it runs (:class:`CheckedBackend`): the true poses must be finite
and inside the arena and, on the physics backend, neither chassis may tilt past
``checks.max_tilt_deg`` or leave the floor. A violation ends the cell with its parameters in
the message; none of its games reach the result table.
"""

from __future__ import annotations

import math
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from learning.experiments.online import session as online
from learning.experiments.online.config import ONLINE_PRESETS, SessionConfig
from learning.experiments.online.session import run_session
from learning.experiments.study.spec import Cell, game_config, physics_params
from learning.qtable import Table, save_qtable
from learning.train.team import greedy_team_games
from sim.core.backend import Backend, Observation
from sim.core.policies import Pose
from sim.core.record import GameRecord
from sim.team.game import TeamRecord
from sim.util.validate import ConfigError

ROW_FIELDS = (
    "game",
    "seed",
    "game_floor_friction",
    "payoff",
    "outcome",
    "duration_s",
    "steps",
)
"""What a cell reports per game: game number (1-based), the seed of the evaluation or session
that played it, the floor friction in force [-] (``None`` on the kinematic backend), payoff
[units], outcome, game time [s] and control steps [-]."""

MAX_HEIGHT = 1.0
"""Highest a chassis centre may be above the floor [m] (it rides at about 0.3 m): above, the
robot was thrown off the floor."""


class GameCheckError(RuntimeError):
    """A game broke a physical invariant (NaN pose, outside the arena, tipped over)."""


@dataclass(frozen=True)
class CellTask:
    """Everything a worker needs to run a cell."""

    cell: Cell
    table: Table | None
    """The sim-trained table (either learner's) for a frozen evaluation or a warm start."""
    max_tilt_deg: float
    """A chassis tilted more than this from upright has tipped over [deg]."""


@dataclass(frozen=True)
class CellResult:
    """A finished cell: its rows, or why it failed, and its wall time."""

    index: int
    rows: list[dict[str, Any]] | None
    error: str | None
    wall_s: float


def run_cell(task: CellTask) -> CellResult:
    """Run one cell; never raises (a failure comes back as ``error`` with the cell's label)."""
    start = time.perf_counter()
    cell = task.cell
    try:
        if cell.measure == "frozen":
            rows = _frozen(task)
        else:
            rows = _online(task)
        return CellResult(cell.index, rows, None, time.perf_counter() - start)
    except GameCheckError as err:
        error = f"{cell.label()}: {err}"
    except Exception as err:  # a crash in a worker must name its cell too
        error = f"{cell.label()}: {type(err).__name__}: {err}"
    return CellResult(cell.index, None, error, time.perf_counter() - start)


# -- the game checks -------------------------------------------------------------------------


class CheckedBackend:
    """A backend whose every step is checked; reads the truth only, so games are unchanged.

    Raises :class:`GameCheckError` naming the game, the step and the invariant. The physics
    checks read each chassis' orientation and height from PyBullet (two pose queries per step,
    a few microseconds; no state is changed, no random number drawn).
    """

    def __init__(self, inner: Backend, max_tilt_deg: float, first_game: int = 1) -> None:
        self.inner = inner
        self.config = inner.config
        self.name = inner.name
        self._max_tilt_rad = math.radians(max_tilt_deg)
        self._max_tilt = max_tilt_deg
        self._game = first_game - 1
        self._step = 0

    def reset(self, invader: Pose, guard: Pose) -> Observation:
        self._game += 1
        self._step = 0
        obs = self.inner.reset(invader, guard)
        self._check(obs)
        return obs

    def step(self, invader_omega: float, guard_omega: float) -> Observation:
        obs = self.inner.step(invader_omega, guard_omega)
        self._step += 1
        self._check(obs)
        return obs

    def use_rng(self, rng: np.random.Generator) -> None:
        self.inner.use_rng(rng)

    def close(self) -> None:
        self.inner.close()

    def _check(self, obs: Observation) -> None:
        arena = self.config.arena
        for who, pose in (("invader", obs.truth.invader), ("guard", obs.truth.guard)):
            if not all(math.isfinite(v) for v in pose):
                self._fail(f"{who} pose is not finite {tuple(pose)}")
            if not (0.0 <= pose.x <= arena and 0.0 <= pose.y <= arena):
                self._fail(f"{who} at ({pose.x:.3f}, {pose.y:.3f}) is outside [0, {arena:g}]^2")
        chassis = self.inner.chassis()
        if chassis is not None:
            self._check_upright(chassis)

    def chassis(self) -> tuple[tuple[float, float], tuple[float, float]] | None:
        return self.inner.chassis()

    def _check_upright(self, chassis: tuple[tuple[float, float], tuple[float, float]]) -> None:
        for who, (tilt, z) in zip(("invader", "guard"), chassis, strict=True):
            if tilt > self._max_tilt_rad:
                self._fail(
                    f"{who} tipped over: tilted {math.degrees(tilt):.1f} deg "
                    f"> {self._max_tilt:g} deg"
                )
            if not 0.0 <= z <= MAX_HEIGHT:
                self._fail(f"{who} left the floor: chassis at z = {z:.3f} m")

    def _fail(self, what: str) -> None:
        raise GameCheckError(f"game {self._game}, step {self._step}: {what}")


def check_record(record: GameRecord, arena: float, game: int) -> None:
    """After the fact: a record's poses finite and inside the arena, its payoff finite."""
    poses = record.trajectory[:, :6]
    if not np.all(np.isfinite(poses)) or not math.isfinite(record.payoff):
        raise GameCheckError(f"game {game}: non-finite pose or payoff in its record")
    xy = poses[:, [0, 1, 3, 4]]
    if np.any(xy < 0.0) or np.any(xy > arena):
        raise GameCheckError(f"game {game}: a robot left the arena [0, {arena:g}]^2")


# -- frozen evaluation -----------------------------------------------------------------------


def _session_config(task: CellTask, games: int, seed: int, friction: float | None, **kw: Any):
    p = task.cell.params
    return SessionConfig(
        guard=p["guard"],
        backend=p["backend"],
        games=games,
        seed=seed,
        physics=physics_params(p, floor_friction=friction),
        game=game_config(p),
        teams=p.get("teams", "1v1"),
        **kw,
    )


def _segments(cell: Cell) -> list[tuple[int, int, float | None, int]]:
    """``(first game, games, floor friction, seed)`` of each part of the cell (two if a drop)."""
    n, g, p = cell.options["games"], cell.params["drop_game"], cell.params
    if not g:
        return [(1, n, p["floor_friction"], cell.seed)]
    return [
        (1, g - 1, p["floor_friction"], cell.seed),
        (g, n - g + 1, p["drop_friction"], cell.drop_seed),
    ]


def _frozen(task: CellTask) -> list[dict[str, Any]]:
    table = task.table
    if table is None:
        raise ConfigError("a frozen evaluation needs a Q-table")
    rows = []
    if task.cell.params.get("teams", "1v1") != "1v1":
        return _frozen_team(task, table)
    for first, games, friction, seed in _segments(task.cell):
        config = _session_config(task, games, seed, friction)

        def world(cfg: SessionConfig, rng: np.random.Generator, first=first) -> CheckedBackend:
            return CheckedBackend(online.session_backend(cfg, rng), task.max_tilt_deg, first)

        evaluation = online.evaluate_on_setup(table, config, games, seed, world)
        for k, record in enumerate(evaluation.records):
            check_record(record, config.game.arena, first + k)
            rows.append(
                _row(
                    first + k,
                    seed,
                    friction,
                    task,
                    record.payoff,
                    record.outcome,
                    record.duration_s,
                    record.steps,
                )
            )
    return rows


def _frozen_team(task: CellTask, table) -> list[dict[str, Any]]:
    """A team cell's frozen games: the table shared by the invader team (kinematic model)."""
    cell = task.cell
    config = _session_config(task, cell.options["games"], cell.seed, None)
    records = greedy_team_games(
        table, config.teams, config.guard, config.games, cell.seed, config.game, record=True
    )
    rows = []
    for k, record in enumerate(records):
        check_team_record(record, config.game.arena, k + 1)
        outcome = " ".join(record.outcomes)
        rows.append(
            _row(k + 1, cell.seed, None, task, record.team_payoff, outcome, record.duration_s,
                 record.steps)
        )  # fmt: skip
    return rows


def check_team_record(record: TeamRecord, arena: float, game: int) -> None:
    """A team record's poses finite and inside the arena, its payoff finite."""
    n = record.n_invaders + record.n_guards
    poses = record.trajectory[:, : 3 * n]
    xy = np.concatenate([poses[:, 0::3], poses[:, 1::3]], axis=1)
    if not np.all(np.isfinite(poses)) or not math.isfinite(record.team_payoff):
        raise GameCheckError(f"game {game}: non-finite pose or payoff in its record")
    if np.any(xy < 0.0) or np.any(xy > arena):
        raise GameCheckError(f"game {game}: a player left the arena [0, {arena:g}]^2")


def _row(game, seed, friction, task, payoff, outcome, duration, steps) -> dict[str, Any]:
    physics = task.cell.params["backend"] == "physics"
    return {
        "game": int(game),
        "seed": int(seed),
        "game_floor_friction": float(friction) if physics else None,
        "payoff": float(payoff),
        "outcome": str(outcome),
        # steps * dt, rounded off its float noise (as the session log does) [s].
        "duration_s": round(float(duration), 9),
        "steps": int(steps),
    }


# -- online sessions -------------------------------------------------------------------------


def _online(task: CellTask) -> list[dict[str, Any]]:
    cell = task.cell
    rows: list[dict[str, Any]] = []
    with tempfile.TemporaryDirectory(prefix="territory-cell-") as tmp:
        init = None
        if cell.options["warm_start"]:
            if task.table is None:
                raise ConfigError("a warm start needs a Q-table")
            init = Path(tmp) / "init.npz"
            save_qtable(init, task.table)
        for part, (first, games, friction, seed) in enumerate(_segments(cell)):
            # The second part continues the first's table and its eq. (13) schedule.
            config = _session_config(
                task,
                games,
                seed,
                friction,
                qtable_init=None if init is None else str(init),
                first_epoch=first - 1,
                schedule=cell.options["schedule"],
                **ONLINE_PRESETS[cell.options["learner"]],
            )
            out = Path(tmp) / f"session-{part}"
            world = None
            if config.teams == "1v1":
                # (A team cell's games are checked after the fact by the team rules' own loop.)
                def world(cfg, rng, first=first):
                    return CheckedBackend(
                        online.session_backend(cfg, rng), task.max_tilt_deg, first
                    )

            result = run_session(config, out, world=world)
            for row in result.log:
                rows.append(
                    _row(
                        first + row["game"] - 1,
                        seed,
                        friction,
                        task,
                        row["payoff"],
                        row["outcome"],
                        row["duration_s"],
                        row["steps"],
                    )
                )
            init = out / "qtable.npz"
    return rows
