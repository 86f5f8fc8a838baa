"""Online learning across successive games on the robots (paper 7.2), with nothing lost.

In the paper's lab the invader learned on the real robots: its Q-table started at zero and was
kept from one game to the next, every game starting from invader (5, 5) and guard (5, 25),
headings 0. :func:`run_session` plays such a *session*: ``games`` successive games on a backend
(the physics robots by default, the kinematic model allowed) in which the per-step
:class:`learning.fql.FQLInvader` learns during play (through :func:`sim.core.game.play_game`) and
keeps its table across games. The table starts at zero or from a Q-table file (a warm start
from simulation, which the paper did not run; its path and sha256 are part of the config).

Choices the paper leaves open (docs/rules.md §3, §4):

- **Learning factors** (``schedule``). ``paper``: eq. (13) with the game index as the epoch:
  game ``k = 0, 1, ...`` plays with ``FQLConfig.factors(first_epoch + k)``, so a 100-game
  session decays ``alpha`` from 0.1 to 0.037 and ``epsilon`` from 0.3 to 0.002, as 100
  training epochs would. ``first_epoch`` shifts the schedule (e.g. to continue a warm
  start's decay); ``decay=False`` holds the factors at ``j = first_epoch`` for the whole
  session. ``finetune``, for a trained table: :func:`finetune_phase` (probe games frozen,
  then greedy learning at :data:`FINETUNE`, undone if it does worse).
- **Start jitter.** Every game starts from the nominal poses plus the lab-like placement error
  of :class:`sim.physics.PhysicsParams` (``start_position_jitter`` [m] per coordinate,
  ``start_heading_jitter`` [rad], Gaussian), drawn by :func:`sim.core.starts.start_jitter` on
  both backends (on the kinematic one, :class:`sim.core.backend.JitteredKinematicBackend`, the
  position figure converted to units); the kinematic players see the true poses (no tracker).
- **Randomness.** Generators spawned from ``SeedSequence(seed)``: child 0 for the invader
  (exploration and tie-breaks), child 1 for the world (start jitter, tracker noise), child 3 for
  a learning guard. No global random state is used.

**Learning guards** (``learn="guard"`` or ``"both"``, docs/rules.md §7): the per-step
:class:`learning.guard.FQLGuard` / :class:`learning.guard.ACGuard` plays the guard's side and
keeps its tables across games, against the fixed invader ``config.invader`` or against the
learning invader (both updating from the same games). Its factors follow its own schedule
with the game as the epoch (:meth:`SessionConfig.guard_factors`); its tables start fresh or
from a guard table file. The checkpoint then holds the guard's tables and generator too, and
the session writes ``guard.npz`` (a guard table file) beside (or, when only the guard learns,
instead of) ``qtable.npz``. The payoff stays the invader's: the guard maximises it.

Nothing lost: before the first game and after every game the session writes ONE checkpoint
(:mod:`learning.experiments.infra.checkpoint`: atomic, with a sha256 over its payload) holding the
Q-table, both generators' ``bit_generator.state``, the game count, the whole log and the last game's
trajectory; every other file in the directory is a view regenerated from it
(:mod:`learning.experiments.online.outputs`). Each game depends only on the Q-table and the
generator states at its start (the invader drops its buffered uniforms at every reset, the tracker
its noise block, the physics backend restores its freshly built world), so ``resume=True``
continues from the last completed game and produces the same Q-table and log, bit for bit, as
a session that was never interrupted.
"""

from __future__ import annotations

import math
import os
import time
from collections.abc import Callable
from dataclasses import dataclass
from datetime import datetime, timezone
from pathlib import Path
from typing import Any

import numpy as np

from learning.experiments.infra.checkpoint import (
    CheckpointError,
    load_checkpoint,
    save_checkpoint,
)
from learning.experiments.judge.evaluate import Evaluation, evaluate_table
from learning.experiments.online.config import (
    SessionConfig,
    load_guard_init_table,
    load_init_table,
)
from learning.experiments.online.outputs import (
    CHECKPOINT,
    CONFIG_FILE,
    FACTOR_COLUMNS,
    SESSION_FILES,
    remove_stale_temp_files,
    session_summary,
    write_figures,
    write_views,
)
from learning.facl import ACFactors, ACInvader
from learning.fql import FQLInvader, StepFactors
from learning.fuzzy import default_rule_base
from learning.guard import ACGuard, FQLGuard
from learning.kernels.team import TeamACL, TeamFQL, play_team_learning_game
from learning.qtable import QTable, Table
from learning.train.guard import fixed_payoff
from learning.train.invader import ne_benchmark
from learning.train.team import greedy_team_games, team_benchmark, team_test_starts
from sim.core.backend import Backend
from sim.core.game import play_game
from sim.core.policies import FixedInvader, Guard, Pose
from sim.core.record import GameRecord
from sim.registry import make_backend
from sim.team.backend import KinematicTeamBackend, TeamBackend
from sim.team.game import TeamGuards, TeamRecord
from sim.team.rules import parse_teams
from sim.util import atomic
from sim.util.limits import MAX_GAMES
from sim.util.validate import ConfigError, check_int, difference_lines

CHECKPOINT_KIND = "territory-online-checkpoint"
"""``kind`` field of a session checkpoint's state."""
CHECKPOINT_VERSION = 1
"""Version of the checkpoint's state layout; bumped when it changes incompatibly."""
_INVADER_STREAM, _WORLD_STREAM, _EVALUATION_STREAM = 0, 1, 2  # SeedSequence children
_GUARD_STREAM = 3  # a learning guard's child, beside the three an invader's session uses


def session_backend(config: SessionConfig, rng: np.random.Generator) -> Backend | TeamBackend:
    """The session's backend, drawing its start jitter (and tracker noise) from ``rng``.

    A team session (``config.teams`` not ``1v1``) gets a team backend
    (:func:`team_session_backend`).
    """
    if config.teams != "1v1":
        return team_session_backend(config, rng)
    return make_backend(
        config.backend, config.game, rng=rng, params=config.physics, start_jitter=True
    )


def team_session_backend(config: SessionConfig, rng: np.random.Generator) -> TeamBackend:
    """The team backend of a team session: the kinematic model, or the robots when built.

    The kinematic team model is ideal: no start jitter and no tracker, so ``rng`` is not
    drawn. The robots' team backend draws its start jitter and tracker noise from ``rng``.
    """
    if config.backend == "kinematic":
        return KinematicTeamBackend(config.game)
    physics_team = physics_team_backend_class()
    return physics_team(config.game, config.physics, teams=parse_teams(config.teams), rng=rng)


def physics_team_backend_class() -> type:
    """The robots' team backend class, or a :class:`ConfigError` naming ``backend``."""
    try:
        from sim.physics.pybullet.team import PhysicsTeamBackend
    except ImportError:
        raise ConfigError(
            "backend: team sessions run on the kinematic model only in this build (no physics "
            "team backend); use --backend kinematic"
        ) from None
    return PhysicsTeamBackend


@dataclass
class _State:
    """What the checkpoint holds: everything needed to play the next game."""

    q: np.ndarray | None
    """The invader's Q-table or actor; None when only the guard learns."""
    invader_rng: np.random.Generator
    world_rng: np.random.Generator
    log: list[dict[str, Any]]
    last_game: GameRecord | None
    wall_s: float
    q_init: np.ndarray | None = None
    """The table a warm start began from (the fine-tuning fall-back puts it back)."""
    critic: np.ndarray | None = None
    """The actor-critic's critic (``q`` is then its actor); None for FQL."""
    guard: tuple[np.ndarray, ...] | None = None
    """A learning guard's ``(q,)`` or ``(actor, critic)``; None when the guard is fixed."""
    guard_rng: np.random.Generator | None = None
    """A learning guard's generator (exploration, tie-breaks)."""

    @property
    def done(self) -> int:
        return len(self.log)

    def tables(self) -> tuple[np.ndarray, ...]:
        """``(q,)`` or ``(actor, critic)``: what the invader learns (``()``: it does not)."""
        if self.q is None:
            return ()
        return (self.q,) if self.critic is None else (self.q, self.critic)


@dataclass
class SessionResult:
    """A session as it stands: the table, one log row per game, the summary and the files."""

    config: SessionConfig
    q: np.ndarray | None
    """The current Q-table ``(rules, actions)``, or the actor-critic's actor ``(rules,)``; None
    when only the guard learns."""
    log: list[dict[str, Any]]
    """One row per game, the columns of ``games.csv``."""
    last_game: GameRecord | None
    """The last game played (``None`` before the first)."""
    summary: dict[str, Any]
    """The contents of ``summary.json``."""
    out: Path
    """The session directory."""
    critic: np.ndarray | None = None
    """The actor-critic's current critic (None for FQL)."""
    guard: tuple[np.ndarray, ...] | None = None
    """A learning guard's current ``(q,)`` or ``(actor, critic)`` (None: a fixed guard)."""

    @property
    def payoffs(self) -> np.ndarray:
        """Payoff of every game so far [units]."""
        return np.array([row["payoff"] for row in self.log])

    @property
    def complete(self) -> bool:
        """All configured games have been played."""
        return len(self.log) == self.config.games


Progress = Callable[[int, int, float], None]
"""``progress(done_games, total_games, running_payoff)``; the running payoff is the mean of
the last 20 games [units] (NaN before the first)."""


def run_session(
    config: SessionConfig,
    out: str | os.PathLike[str],
    resume: bool = False,
    progress: Progress | None = None,
    reference_level: float | None = None,
    world: Callable[[SessionConfig, np.random.Generator], Backend] | None = None,
    figures: bool = True,
) -> SessionResult:
    """Play (or, with ``resume``, continue) an online session into directory ``out``.

    ``world`` builds the backend from the session's config and world generator instead of
    :func:`session_backend` (a study wraps it to check every game); it must play the same games.

    A new session refuses a directory that already holds a session's files; ``resume``
    refuses a directory without a checkpoint, a corrupt or truncated checkpoint and one whose
    settings differ from ``config``; both refuse a directory another process is running a
    session in (all as :class:`ConfigError` with the reason). ``reference_level`` is the
    payoff of a sim-trained table on the same backend [units], drawn in the payoff figure and
    kept in the summary; the NE line is the NE invader from the nominal start positions,
    headings 0. Checkpoints before the first game and after every game; ``progress`` is
    called once on entry and after every game. Writes the figures once the session is
    complete (also when resuming a complete session, which plays nothing); ``figures=False``
    writes everything else (a batch of sessions that draws them all in one figure of its own).
    """
    out = Path(out)
    if resume:
        _require_checkpoint(out)
    else:
        _refuse_existing(out)
        out.mkdir(parents=True, exist_ok=True)
    with atomic.exclusive_dir(out, "a session"):
        if resume:
            state = _resume(config, out)
        else:
            _refuse_existing(out)  # again, now that no other process can start one here
            state = _fresh(config)
            _checkpoint(out, config, state)
        remove_stale_temp_files(out)
        atomic.write_json(out / CONFIG_FILE, config.to_dict())
        views = {"ne_payoff": benchmark_payoff(config), "reference_level": reference_level}
        summary = write_views(
            out, config, state.tables(), state.log, state.wall_s, **views, guard=state.guard
        )
        if progress is not None:
            progress(state.done, config.games, _running(state.log))
        if state.done < config.games:
            summary = _play(config, out, state, progress, views, world or session_backend)
        if figures:
            write_figures(out, config, state.log, state.last_game, **views)
    return SessionResult(
        config, state.q, state.log, state.last_game, summary, out, state.critic, state.guard
    )


def benchmark_payoff(config: SessionConfig) -> float:
    """The payoff [units] of the session's benchmark line, from the nominal starts, headings 0.

    The NE invader against the session's fixed guard (an invader learning; a team session:
    the pairwise-NE team payoff); the optimal guard against the fixed invader (a guard
    learning); the NE invader against the optimal guard (both learning: the saddle point).
    """
    if config.teams != "1v1":
        return team_benchmark(config.teams, config.guard, config.game).team_payoff
    starts = (config.invader_start[:2], config.guard_start[:2])
    if config.learn == "guard":
        return fixed_payoff(config.invader, "optimal", *starts, config.game)
    guard = config.guard if config.learn == "invader" else "optimal"
    return ne_benchmark(guard, *starts, config.game)


def _play(
    config: SessionConfig,
    out: Path,
    state: _State,
    progress: Progress | None,
    views: dict[str, float | None],
    world: Callable[[SessionConfig, np.random.Generator], Backend],
) -> dict[str, Any]:
    # Plays the remaining games; returns the summary the views were last written with.
    rb = default_rule_base()
    i0, g0 = Pose(*config.invader_start), Pose(*config.guard_start)
    team = config.teams != "1v1"
    if team:
        team_starts = team_test_starts(config.teams, config.game)
        team_guards = TeamGuards(config.game, config.guard)
    backend = world(config, state.world_rng)
    run_start, earlier_runs = time.perf_counter(), state.wall_s
    summary: dict[str, Any] = {}
    try:
        for k in range(state.done, config.games):
            start = time.perf_counter()
            factors, phase = config.game_plan(k, [row["payoff"] for row in state.log])
            if phase == "frozen" and state.log[-1]["phase"] == "learn":  # (not after a probe)
                # The fall-back: the table as given.
                state.q[:] = state.q_init if state.q_init is not None else load_init_table(config).q
            # The invader updates state.q (and the critic) in place as it plays.
            if team:
                learners: TeamFQL | TeamACL
                if state.critic is None:
                    learners = TeamFQL(state.q, rb, factors, config.game, state.invader_rng)
                else:
                    learners = TeamACL(
                        state.q, state.critic, rb, factors, config.game, state.invader_rng
                    )
                record = play_team_learning_game(backend, learners, team_guards, *team_starts)
            elif not config.learns_invader:
                invader = FixedInvader(config.game, config.invader)
            elif state.critic is None:
                invader = FQLInvader(state.q, rb, factors, config.game, state.invader_rng)
            else:
                invader = ACInvader(
                    state.q, state.critic, rb, factors, config.game, state.invader_rng
                )
            guard_factors = config.guard_factors(k) if config.learns_guard else None
            if not team:
                guard = _guard(config, state, guard_factors, rb)
                record = play_game(backend, invader, guard, i0, g0)
            now = time.perf_counter()
            if not config.learns_invader:  # the guard's factors are the session's
                factors, guard_factors = guard_factors, None
            row = _log_row(k, config.epoch(k), factors, config.learner, phase, record, now - start)
            if guard_factors is not None:
                row = _with_guard_factors(row, guard_factors, config.learner)
            state.log.append(row)
            state.last_game = record
            state.wall_s = earlier_runs + (now - run_start)
            _checkpoint(out, config, state)  # the commit point of game k
            summary = write_views(
                out, config, state.tables(), state.log, state.wall_s, **views, guard=state.guard
            )
            if progress is not None:
                progress(state.done, config.games, _running(state.log))
    finally:
        backend.close()
    return summary


def _guard(config: SessionConfig, state: _State, factors, rb) -> Any:
    # The fixed guard, or the learning guard on the session's tables (updated in place).
    if state.guard is None:
        return Guard(config.game, config.guard)
    if config.learner == "fql":
        return FQLGuard(state.guard[0], rb, factors, config.game, state.guard_rng, config.frame)
    actor, critic = state.guard
    return ACGuard(actor, critic, rb, factors, config.game, state.guard_rng, config.frame)


def _with_guard_factors(
    row: dict[str, Any], f: StepFactors | ACFactors, learner: str
) -> dict[str, Any]:
    # Both sides learning: the guard's factors follow the invader's, as games.csv orders them.
    out: dict[str, Any] = {}
    last = FACTOR_COLUMNS[learner][-1]
    for name, value in row.items():
        out[name] = value
        if name == last:
            out.update({f"guard_{n}": float(getattr(f, n)) for n in FACTOR_COLUMNS[learner]})
    return out


def _log_row(
    k: int,
    epoch: int,
    f: StepFactors | ACFactors,
    learner: str,
    phase: str,
    rec: GameRecord | TeamRecord,
    wall: float,
) -> dict[str, Any]:
    start = rec.trajectory[0]
    factors = {name: getattr(f, name) for name in FACTOR_COLUMNS[learner]}
    if isinstance(rec, TeamRecord):
        # The team payoff, every invader's outcome and how many reached; the start columns
        # hold I_0's and G_0's poses.
        n = rec.n_invaders
        start = np.concatenate([start[0:3], start[3 * n : 3 * n + 3]])
        result = {"payoff": float(rec.team_payoff), "outcome": " ".join(rec.outcomes),
                  "reached": rec.reached}  # fmt: skip
    else:
        result = {"payoff": float(rec.payoff), "outcome": rec.outcome}
    return {
        "game": k + 1,
        **result,
        "phase": phase,
        # steps * dt, rounded off its float noise (15.290000000000001 -> 15.29) [s].
        "duration_s": round(rec.duration_s, 9),
        "steps": int(rec.steps),
        "epoch": epoch,
        **{name: float(value) for name, value in factors.items()},
        # The jittered start poses actually played (true poses) [units, rad].
        "invader_x0": float(start[0]),
        "invader_y0": float(start[1]),
        "invader_phi0": float(start[2]),
        "guard_x0": float(start[3]),
        "guard_y0": float(start[4]),
        "guard_phi0": float(start[5]),
        # Wall-clock figures (not reproducible, excluded from the identity): play time [s].
        "wall_s": wall,
        "wall_end_utc": datetime.now(timezone.utc).isoformat(timespec="seconds"),
    }


def _running(log: list[dict[str, Any]]) -> float:
    tail = [row["payoff"] for row in log[-20:]]
    return float(np.mean(tail)) if tail else math.nan


# -- starting, checkpointing, resuming -------------------------------------------------------


def _generators(seed: int) -> tuple[np.random.Generator, np.random.Generator]:
    children = np.random.SeedSequence(seed).spawn(3)
    return (
        np.random.Generator(np.random.PCG64(children[_INVADER_STREAM])),
        np.random.Generator(np.random.PCG64(children[_WORLD_STREAM])),
    )


def _fresh(config: SessionConfig) -> _State:
    rb = default_rule_base()
    critic = None
    if config.learner == "facl":
        if config.qtable_init is None:
            q, critic = config.facl.new_tables(rb)
        else:
            table = load_init_table(config)
            q, critic = (
                np.array(a, dtype=np.float64, order="C") for a in (table.actor, table.critic)
            )
    elif config.qtable_init is None:
        q = np.zeros((rb.n_rules, rb.n_actions))
    else:
        q = np.array(load_init_table(config).q, dtype=np.float64, order="C")
    invader_rng, world_rng = _generators(config.seed)
    # Only FQL's fine-tuning falls back to the table it began from.
    q_init = None if config.qtable_init is None or critic is not None else q.copy()
    if not config.learns_invader:
        q = critic = None
    guard, guard_rng = None, None
    if config.learns_guard:
        guard, guard_rng = _fresh_guard_tables(config), _guard_generator(config.seed)
    return _State(q, invader_rng, world_rng, [], None, 0.0, q_init, critic, guard, guard_rng)


def _fresh_guard_tables(config: SessionConfig) -> tuple[np.ndarray, ...]:
    # Zero (FQL), the zero actor (the irrational guard), or the warm-start guard table's.
    rb = default_rule_base()
    if config.guard_qtable_init is not None:
        table = load_guard_init_table(config)
        arrays = (table.q,) if isinstance(table, QTable) else (table.actor, table.critic)
        return tuple(np.array(a, dtype=np.float64, order="C") for a in arrays)
    if config.learner == "fql":
        return (np.zeros((rb.n_rules, rb.n_actions)),)
    return tuple(config.guard_facl.new_tables(rb))


def _guard_generator(seed: int) -> np.random.Generator:
    child = np.random.SeedSequence(seed).spawn(_GUARD_STREAM + 1)[_GUARD_STREAM]
    return np.random.Generator(np.random.PCG64(child))


def _checkpoint(out: Path, config: SessionConfig, state: _State) -> None:
    last = state.last_game
    payload = {
        "kind": CHECKPOINT_KIND,
        "version": CHECKPOINT_VERSION,
        "config": config.to_dict(),
        "games_done": state.done,
        "rng": {
            "invader": state.invader_rng.bit_generator.state,
            "world": state.world_rng.bit_generator.state,
            **({} if state.guard_rng is None else {"guard": state.guard_rng.bit_generator.state}),
        },
        "log": state.log,
        "last_game": _last_game_fields(last),
        "wall_s": state.wall_s,
    }
    trajectory = np.zeros((0, 8)) if last is None else last.trajectory
    # An invader's session keeps its arrays in their order of old: the same file, bit for bit.
    arrays = {} if state.q is None else {"q": state.q}
    arrays["last_trajectory"] = trajectory
    for name, table in zip(("guard_q", "guard_critic"), state.guard or (), strict=False):
        arrays[name] = table
    if state.critic is not None:
        arrays["critic"] = state.critic
    if state.q_init is not None:  # a warm start resumes without its file (moved, deleted)
        arrays["q_init"] = state.q_init
    save_checkpoint(out / CHECKPOINT, payload, arrays)


def _last_game_fields(last: GameRecord | TeamRecord | None) -> dict[str, Any] | None:
    if last is None:
        return None
    if isinstance(last, TeamRecord):
        return {
            "outcomes": list(last.outcomes),
            "payoffs": list(last.payoffs),
            "invader_steps": list(last.invader_steps),
            "steps": last.steps,
            "dt": last.dt,
            "n_guards": last.n_guards,
        }
    return {"outcome": last.outcome, "payoff": last.payoff, "steps": last.steps, "dt": last.dt}


def _last_game_record(last: dict[str, Any] | None, trajectory: np.ndarray):
    if last is None:
        return None
    if "outcomes" in last:
        return TeamRecord(
            outcomes=tuple(last["outcomes"]),
            payoffs=tuple(float(v) for v in last["payoffs"]),
            invader_steps=tuple(int(v) for v in last["invader_steps"]),
            steps=int(last["steps"]),
            dt=float(last["dt"]),
            n_guards=int(last["n_guards"]),
            trajectory=trajectory,
        )
    return GameRecord(trajectory, last["outcome"], last["payoff"], last["steps"], last["dt"])


def _require_checkpoint(out: Path) -> None:
    if not (out / CHECKPOINT).is_file():
        where = (
            "does not exist" if not out.exists() else f"holds no session checkpoint ({CHECKPOINT})"
        )
        raise ConfigError(
            f"--resume: nothing to resume, {out} {where}; start a new session without --resume"
        )


def read_checkpoint(out: str | os.PathLike[str]) -> tuple[dict[str, Any], dict[str, np.ndarray]]:
    """Load and verify the session checkpoint in ``out``; :class:`ConfigError` if unusable."""
    out = Path(out)
    _require_checkpoint(out)
    path = out / CHECKPOINT
    try:
        payload, arrays = load_checkpoint(path)
    except CheckpointError as err:
        raise ConfigError(f"--resume: cannot resume from {out}: {err}") from None
    if payload.get("kind") != CHECKPOINT_KIND or payload.get("version") != CHECKPOINT_VERSION:
        raise ConfigError(
            f"--resume: {path} is not a version-{CHECKPOINT_VERSION} online-session checkpoint"
        )
    return payload, arrays


def load_session_config(out: str | os.PathLike[str]) -> SessionConfig:
    """The configuration of the session in ``out``, from its verified checkpoint.

    The CLI's ``--resume`` can continue a session without the user repeating its settings.
    """
    return SessionConfig.from_dict(read_checkpoint(out)[0]["config"])


def _resume(config: SessionConfig, out: Path) -> _State:
    payload, arrays = read_checkpoint(out)
    try:  # in today's form: a setting added since the checkpoint was written has its default
        stored = SessionConfig.from_dict(payload["config"]).to_dict()
    except ConfigError:
        stored = payload["config"]
    requested = config.to_dict()
    for name in ("qtable_init", "guard_qtable_init"):  # a table is known by its sha256
        if name in stored and stored.get(f"{name}_sha256") == requested.get(f"{name}_sha256"):
            requested[name] = stored.get(name)
    differences = _differences(stored, requested)
    learned = [d.get("learn", "invader") for d in (stored, requested)]
    if learned[0] != learned[1]:  # the other side's fields follow; name the cause alone
        differences = [f"learn: checkpoint has {learned[0]!r}, requested {learned[1]!r}"]
    if differences:
        raise ConfigError(
            f"--resume: the settings differ from the checkpoint's in {out}: "
            + "; ".join(differences)
            + ". Resume with the original settings, or start a new session in another directory"
        )
    try:
        q, critic = arrays.get("q"), arrays.get("critic")
        if config.learns_invader:
            _check_tables(q, critic, config.learner, config.facl.heading_sets, "")
        elif q is not None or critic is not None:
            raise ValueError("an invader's table in a session where only the guard learns")
        guard, guard_rng = None, None
        if config.learns_guard:
            gq, gc = arrays.get("guard_q"), arrays.get("guard_critic")
            _check_tables(gq, gc, config.learner, config.guard_facl.heading_sets, "guard_")
            guard = tuple(np.ascontiguousarray(a) for a in (gq, gc) if a is not None)
            guard_rng = _restore_generator(payload["rng"]["guard"])
        invader_rng = _restore_generator(payload["rng"]["invader"])
        world_rng = _restore_generator(payload["rng"]["world"])
        # Sessions logged before the schedules had phases learned in every game.
        log = [{"phase": "learn", **row} for row in payload["log"]]
        if payload["games_done"] != len(log) or len(log) > config.games:
            raise ValueError(f"games_done {payload['games_done']} vs {len(log)} log rows")
        record = _last_game_record(payload["last_game"], arrays["last_trajectory"])
        wall = float(payload["wall_s"])
    except (KeyError, TypeError, ValueError) as err:
        raise ConfigError(
            f"--resume: checkpoint in {out} is inconsistent ({err}), refused"
        ) from None
    q_init = arrays.get("q_init")
    if critic is not None:
        critic = np.ascontiguousarray(critic)
    if q is not None:
        q = np.ascontiguousarray(q)
    return _State(q, invader_rng, world_rng, log, record, wall, q_init, critic, guard, guard_rng)


def _check_tables(
    q: np.ndarray | None, critic: np.ndarray | None, learner: str, heading_sets: int, prefix: str
) -> None:
    # A checkpoint's tables of one side have the learner's shapes (ValueError if not).
    rb = default_rule_base()
    if learner == "facl":
        shapes = ((rb.n_rules,), (rb.n_rules, heading_sets))
    else:
        shapes = ((rb.n_rules, rb.n_actions), None)
    if q is None:
        raise ValueError(f"{prefix}q missing")
    if q.dtype != np.float64 or q.shape != shapes[0]:
        raise ValueError(f"{prefix}q has {q.dtype} shape {q.shape}")
    if (None if critic is None else critic.shape) != shapes[1]:
        raise ValueError(f"{prefix}critic has shape {None if critic is None else critic.shape}")


def _restore_generator(state: dict[str, Any]) -> np.random.Generator:
    if state.get("bit_generator") != "PCG64":
        raise ValueError(f"unexpected bit generator {state.get('bit_generator')!r}")
    bits = np.random.PCG64()
    bits.state = state
    return np.random.Generator(bits)


def _differences(stored: Any, requested: Any) -> list[str]:
    """The leaves where a checkpoint's config and the requested one differ, sorted by key."""
    return difference_lines(
        stored,
        requested,
        "",
        sides=("checkpoint", "request"),
        changed="checkpoint has {a!r}, requested {b!r}",
        by_key=True,
    )


def _refuse_existing(out: Path) -> None:
    if out.exists() and not out.is_dir():
        raise ConfigError(f"--out: {out} exists and is not a directory")
    if not out.exists():
        return
    present = [name for name in SESSION_FILES if (out / name).exists()]
    if not present:
        return
    if (out / CHECKPOINT).exists():
        try:
            payload, _ = load_checkpoint(out / CHECKPOINT)
            what = (
                f"an online session ({payload['games_done']} of {payload['config']['games']} games)"
            )
        except (CheckpointError, KeyError, TypeError):
            what = "an online session (its checkpoint is unreadable)"
    else:
        what = f"files of an online session ({', '.join(present)})"
    raise ConfigError(
        f"--out: {out} already holds {what}; continue it with --resume or choose another directory"
    )


# -- evaluation of a fixed table (paper 7.1), for the reference level -------------------------


def evaluate_qtable(table: Table, config: SessionConfig, games: int = 10) -> np.ndarray:
    """Payoffs [units] of ``games`` greedy games of a fixed ``table`` on the session's setup.

    The paper's sim-to-real check (7.1: a sim-trained table on the robots, 10 games): same
    backend, guard, starts and jitter as ``config``, ``alpha = gamma = epsilon = 0``, the
    table left unchanged. Its random streams are SeedSequence(seed) child 2, apart from the
    session's. The mean is the ``reference_level`` of :func:`run_session`.
    """
    check_int("games", games, 1, MAX_GAMES)
    if isinstance(table, QTable) and table.defuzz != config.fql.defuzz:
        raise ConfigError(
            f"table: trained with defuzz={table.defuzz!r}, the session uses {config.fql.defuzz!r}"
        )
    root = np.random.SeedSequence(config.seed).spawn(3)[_EVALUATION_STREAM]
    if config.teams != "1v1":
        if config.backend != "kinematic":
            raise ConfigError("reference table: a team session's level is measured on kinematic")
        records = greedy_team_games(table, config.teams, config.guard, games, root, config.game)
        return np.array([r.team_payoff for r in records])
    return evaluate_on_setup(table, config, games, root).payoffs


def evaluate_on_setup(
    table: Table,
    config: SessionConfig,
    games: int,
    seed: int | np.random.SeedSequence,
    world: Callable[[SessionConfig, np.random.Generator], Backend] | None = None,
) -> Evaluation:
    """``table`` played greedily for ``games`` games on the setup of ``config``.

    Backend, guard, starts and jitter as the session would have them; ``world`` builds the
    backend instead of :func:`session_backend` (a study wraps it to check every game).
    """
    build = world or session_backend
    return evaluate_table(
        table,
        config.guard,
        games=games,
        seed=seed,
        config=config.game,
        invader_start=config.invader_start,
        guard_start=config.guard_start,
        world=lambda rng: build(config, rng),
    )


__all__ = [
    "SessionResult",
    "evaluate_on_setup",
    "evaluate_qtable",
    "load_session_config",
    "read_checkpoint",
    "run_session",
    "session_backend",
    "session_summary",
]
