"""Online learning across successive games on the robots (paper 7.2), with nothing lost.

In the paper's lab the invader learned on the real robots: its Q-table started at zero and was
kept from one game to the next, every game starting from invader (5, 5) and guard (5, 25),
headings 0. :func:`run_session` plays such a *session*: ``games`` successive games on a backend
(the physics robots by default, the kinematic model allowed) in which the per-step
:class:`learning.fql.FQLInvader` learns during play (through :func:`sim.game.play_game`) and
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
  ``start_heading_jitter`` [rad], Gaussian), drawn by :func:`sim.starts.start_jitter` on
  both backends (on the kinematic one, :class:`sim.backend.JitteredKinematicBackend`, the
  position figure converted to units); the kinematic players see the true poses (no tracker).
- **Randomness.** Two generators spawned from ``SeedSequence(seed)``: child 0 for the invader
  (exploration and tie-breaks), child 1 for the world (start jitter, tracker noise). No global
  random state is used.

Nothing lost: before the first game and after every game the session writes ONE checkpoint
(:mod:`learning.checkpoint`: atomic, with a sha256 over its payload) holding the Q-table, both
generators' ``bit_generator.state``, the game count, the whole log and the last game's
trajectory; every other file in the directory is a view regenerated from it
(:mod:`learning.online_outputs`). Each game depends only on the Q-table and the generator
states at its start (the invader drops its buffered uniforms at every reset, the tracker its
noise block, the physics backend restores its freshly built world), so ``resume=True``
continues from the last completed game and produces the same Q-table and log, bit for bit, as
a session that was never interrupted.
"""

from __future__ import annotations

import json
import math
import os
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass, field, fields, replace
from datetime import datetime, timezone
from pathlib import Path
from typing import Any

import numpy as np

from learning.checkpoint import CheckpointError, file_sha256, load_checkpoint, save_checkpoint
from learning.evaluate import Evaluation, evaluate_table
from learning.fql import FQLConfig, FQLInvader, LearningSchedule, StepFactors
from learning.fuzzy import default_rule_base
from learning.online_outputs import (
    CHECKPOINT,
    CONFIG_FILE,
    OWN_FILES,
    remove_stale_temp_files,
    session_summary,
    write_figures,
    write_views,
)
from learning.qtable import QTable, QTableError, load_qtable
from learning.study import ne_benchmark
from sim import atomic
from sim.backend import Backend
from sim.backends import BACKENDS, make_backend
from sim.config import DEFAULT_GUARD_START, DEFAULT_INVADER_START, GameConfig
from sim.game import play_game
from sim.physics import PhysicsParams
from sim.policies import GUARDS, Guard, Pose
from sim.record import GameRecord
from sim.rules import check_starts
from sim.validate import (
    MISSING,
    ConfigError,
    check_choice,
    check_int,
    check_keys,
    config_differences,
)

CHECKPOINT_KIND = "territory-online-checkpoint"
"""``kind`` field of a session checkpoint's state."""
CHECKPOINT_VERSION = 1
"""Version of the checkpoint's state layout; bumped when it changes incompatibly."""
_INVADER_STREAM, _WORLD_STREAM, _EVALUATION_STREAM = 0, 1, 2  # SeedSequence children

ONLINE_SCHEDULES = ("paper", "finetune")
"""Named online schedules of the learning factors (:attr:`SessionConfig.schedule`)."""
FINETUNE = LearningSchedule(
    alpha0=0.01, alpha_decay=1.0, gamma0=0.0, gamma_decay=1.0, epsilon0=0.0, epsilon_decay=1.0
)
"""Learning factors of the ``finetune`` schedule's learning games: a constant small learning
rate, no discount (the trained table's values are the one-step rewards of eq. 12: its
discount had decayed to nothing long before training ended) and no exploration."""
FINETUNE_PROBE = 10
"""Games the ``finetune`` schedule first plays the table frozen, to measure its level [-]."""
FINETUNE_WINDOW = 10
"""Learning games whose mean payoff is compared with the frozen level [-]."""
FINETUNE_MARGIN = 0.02
"""Least margin [units] by which a window's mean may exceed the frozen level before the table
is put back and frozen for the rest of the session; more when the probe games spread."""
FINETUNE_REACHING = 0.8
"""Share of probe games that reached the territory from which the table stays frozen [-]."""
FINETUNE_SPREAD = 3.0
"""The margin is at least this many standard errors of the difference of the two means
(from the probe games' spread): chance alone seldom moves a window so far [-]."""


@dataclass(frozen=True)
class SessionConfig:
    """Everything that defines an online session; equal configs give identical sessions."""

    guard: str = "optimal"
    """The guard strategy (paper 3.1 ``optimal``, 3.2 ``irrational``)."""
    backend: str = "physics"
    """``physics`` (the Husky-like robots, docs/rules.md §4) or ``kinematic`` (docs/rules.md §1)."""
    games: int = 100
    """Successive games in the session [-] (paper 7.2: 100 vs optimal, 50 vs irrational)."""
    seed: int = 0
    """Root of the ``SeedSequence`` the invader's and the world's generators are spawned from."""
    fql: FQLConfig = field(default_factory=FQLConfig)
    """The learner: schedule of eq. (13), reward weights, defuzzification."""
    first_epoch: int = 0
    """Epoch ``j`` of eq. (13) used for the first game [-]."""
    decay: bool = True
    """Game ``k`` uses ``j = first_epoch + k``; ``False`` keeps ``j = first_epoch`` throughout."""
    schedule: str = "paper"
    """How the learning factors move from game to game (:data:`ONLINE_SCHEDULES`):
    ``paper``, eq. (13) of ``fql.schedule`` with the game as the epoch; ``finetune``, for a
    table trained beforehand (needs ``qtable_init``): frozen games to measure its level, then
    gentle greedy learning that is undone if it does worse (:func:`finetune_phase`)."""
    qtable_init: str | None = None
    """Q-table file to start from (warm start); ``None`` starts from a zero table. Stored as
    an absolute path."""
    qtable_init_sha256: str | None = None
    """sha256 of ``qtable_init``; computed from the file when not given."""
    invader_start: tuple[float, float, float] = (*DEFAULT_INVADER_START, 0.0)
    """Nominal invader start ``(x [units], y [units], heading [rad])``."""
    guard_start: tuple[float, float, float] = (*DEFAULT_GUARD_START, 0.0)
    """Nominal guard start ``(x [units], y [units], heading [rad])``."""
    physics: PhysicsParams = field(default_factory=PhysicsParams)
    """Physics parameters; their start jitter also applies on the kinematic backend."""
    game: GameConfig = field(default_factory=GameConfig)
    """The rules of the game."""

    def __post_init__(self) -> None:
        check_choice("guard", self.guard, GUARDS)
        check_choice("backend", self.backend, BACKENDS)
        check_int("games", self.games, 1)
        check_int("seed", self.seed, 0)
        check_int("first_epoch", self.first_epoch, 0)
        if not isinstance(self.decay, bool):
            raise ConfigError(f"decay: must be True or False, got {self.decay!r}")
        check_choice("schedule", self.schedule, ONLINE_SCHEDULES)
        if self.schedule == "finetune" and self.qtable_init is None:
            raise ConfigError(
                "schedule: finetune refines a trained table; give one to start from "
                "(qtable_init, territory online --qtable-init FILE)"
            )
        for name, kind in (("fql", FQLConfig), ("physics", PhysicsParams), ("game", GameConfig)):
            if not isinstance(getattr(self, name), kind):
                raise ConfigError(f"{name}: must be a {kind.__name__}")
        starts = check_starts(self.game, self.invader_start, self.guard_start)
        for name, pose in zip(("invader_start", "guard_start"), starts, strict=True):
            object.__setattr__(self, name, tuple(pose))
        if self.qtable_init is None:
            if self.qtable_init_sha256 is not None:
                raise ConfigError("qtable_init_sha256: given without qtable_init")
            return
        if not isinstance(self.qtable_init, (str, Path)):
            raise ConfigError(f"qtable_init: must be a file path, got {self.qtable_init!r}")
        object.__setattr__(self, "qtable_init", str(Path(self.qtable_init).resolve()))
        if self.qtable_init_sha256 is None:
            # A new session: check the file now, so bad input fails before anything runs.
            load_init_table(self, check_digest=False)
            object.__setattr__(self, "qtable_init_sha256", file_sha256(self.qtable_init))

    def epoch(self, k: int) -> int:
        """Epoch ``j`` of eq. (13) for game ``k = 0, 1, ...`` of the session."""
        return self.first_epoch + k if self.decay else self.first_epoch

    def factors(self, k: int) -> StepFactors:
        """Learning factors of game ``k = 0, 1, ...`` when it learns.

        The :attr:`schedule` at :meth:`epoch`; :meth:`game_plan` says whether it learns.
        """
        if self.schedule == "finetune":
            return replace(self.fql, schedule=FINETUNE).factors(self.epoch(k))
        return self.fql.factors(self.epoch(k))

    def game_plan(self, k: int, payoffs: list[float]) -> tuple[StepFactors, str]:
        """Factors and phase of game ``k`` after games that scored ``payoffs`` [units].

        ``paper`` learns in every game; ``finetune`` follows :func:`finetune_phase` (its
        ``probe`` and ``frozen`` games play greedily without learning).
        """
        if self.schedule != "finetune":
            return self.factors(k), "learn"
        phase = finetune_phase(payoffs, self.game.territory_radius)
        return (self.factors(k) if phase == "learn" else self.fql.greedy()), phase

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready form (``session.json``, the checkpoint, the Q-table's metadata)."""
        return _json_normal(asdict(self))

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> SessionConfig:
        """Inverse of :meth:`to_dict`; raises :class:`ConfigError` on unknown or bad fields."""
        try:
            d = dict(data)
            _no_unknown(cls, d, "")
            fql = dict(d.get("fql", {}))
            _no_unknown(FQLConfig, fql, "fql.")
            if "schedule" in fql:
                _no_unknown(LearningSchedule, fql["schedule"], "fql.schedule.")
                fql["schedule"] = LearningSchedule(**fql["schedule"])
            d["fql"] = FQLConfig(**fql)
            if "physics" in d:
                d["physics"] = PhysicsParams.from_dict(d["physics"])
            if "game" in d:
                _no_unknown(GameConfig, d["game"], "game.")
                d["game"] = GameConfig(**d["game"])
            for name in ("invader_start", "guard_start"):
                if name in d:
                    d[name] = tuple(d[name])
            return cls(**d)
        except (TypeError, AttributeError) as err:
            raise ConfigError(f"session config: malformed ({err})") from None


def _no_unknown(cls: type, data: dict[str, Any], prefix: str) -> None:
    check_keys("session config", data, [f.name for f in fields(cls)], prefix)


def _json_normal(obj: Any) -> Any:
    # Through JSON and back: tuples become lists, as they come back from a file.
    return json.loads(json.dumps(obj))


def load_init_table(config: SessionConfig, check_digest: bool = True) -> QTable:
    """Load and check the warm-start table of ``config`` (raises :class:`ConfigError`).

    It must fit the session's rule base and defuzzification; with ``check_digest`` its sha256
    must still be the one recorded in the config.
    """
    path = config.qtable_init
    if path is None:
        raise ConfigError("qtable_init: the session starts from a zero table")
    try:
        table = load_qtable(path)
    except QTableError as err:
        raise ConfigError(f"qtable_init: {err}") from None
    rb = default_rule_base()
    expected = (rb.n_rules, rb.n_actions)
    same_rules = table.q.shape == expected and all(
        np.array_equal(getattr(table.rule_base, a), getattr(rb, a))
        for a in ("theta_centres", "d_centres", "actions")
    )
    if not same_rules:
        raise ConfigError(
            f"qtable_init: {path} has shape {table.q.shape} over other fuzzy partitions; "
            f"the session's rule base (docs/rules.md §3) needs {expected}"
        )
    if table.defuzz != config.fql.defuzz:
        raise ConfigError(
            f"qtable_init: {path} was trained with defuzz={table.defuzz!r}, but the session "
            f"uses fql.defuzz={config.fql.defuzz!r}"
        )
    if check_digest and file_sha256(path) != config.qtable_init_sha256:
        raise ConfigError(f"qtable_init: {path} changed since its sha256 was recorded")
    return table


def session_backend(config: SessionConfig, rng: np.random.Generator) -> Backend:
    """The session's backend, drawing its start jitter (and tracker noise) from ``rng``."""
    return make_backend(
        config.backend, config.game, rng=rng, params=config.physics, start_jitter=True
    )


@dataclass
class _State:
    """What the checkpoint holds: everything needed to play the next game."""

    q: np.ndarray
    invader_rng: np.random.Generator
    world_rng: np.random.Generator
    log: list[dict[str, Any]]
    last_game: GameRecord | None
    wall_s: float

    @property
    def done(self) -> int:
        return len(self.log)


@dataclass
class SessionResult:
    """A session as it stands: the table, one log row per game, the summary and the files."""

    config: SessionConfig
    q: np.ndarray
    """The current Q-table ``(rules, actions)``."""
    log: list[dict[str, Any]]
    """One row per game, the columns of ``games.csv``."""
    last_game: GameRecord | None
    """The last game played (``None`` before the first)."""
    summary: dict[str, Any]
    """The contents of ``summary.json``."""
    out: Path
    """The session directory."""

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
    complete (also when resuming a complete session, which plays nothing).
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
        ne = ne_benchmark(
            config.guard, config.invader_start[:2], config.guard_start[:2], config.game
        )
        views = {"ne_payoff": ne, "reference_level": reference_level}
        summary = write_views(out, config, state.q, state.log, state.wall_s, **views)
        if progress is not None:
            progress(state.done, config.games, _running(state.log))
        if state.done < config.games:
            summary = _play(config, out, state, progress, views, world or session_backend)
        write_figures(out, config, state.log, state.last_game, **views)
    return SessionResult(config, state.q, state.log, state.last_game, summary, out)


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
    backend = world(config, state.world_rng)
    run_start, earlier_runs = time.perf_counter(), state.wall_s
    summary: dict[str, Any] = {}
    try:
        for k in range(state.done, config.games):
            start = time.perf_counter()
            factors, phase = config.game_plan(k, [row["payoff"] for row in state.log])
            if phase == "frozen" and state.log[-1]["phase"] == "learn":  # (not after a probe)
                state.q[:] = load_init_table(config).q  # the fall-back: the table as given
            # The invader updates state.q in place as it plays (eq. 9).
            invader = FQLInvader(state.q, rb, factors, config.game, state.invader_rng)
            record = play_game(backend, invader, Guard(config.game, config.guard), i0, g0)
            now = time.perf_counter()
            state.log.append(_log_row(k, config.epoch(k), factors, phase, record, now - start))
            state.last_game = record
            state.wall_s = earlier_runs + (now - run_start)
            _checkpoint(out, config, state)  # the commit point of game k
            summary = write_views(out, config, state.q, state.log, state.wall_s, **views)
            if progress is not None:
                progress(state.done, config.games, _running(state.log))
    finally:
        backend.close()
    return summary


def finetune_phase(payoffs: list[float], reached: float = 2.0) -> str:
    """What the ``finetune`` schedule does in the game after those with ``payoffs`` [units].

    ``probe`` for the first :data:`FINETUNE_PROBE` games: the table plays frozen, and their
    mean is its level on this world. If at least :data:`FINETUNE_REACHING` of the probe games
    reached the territory (payoff <= ``reached``, the territory radius), the table is at or
    next to the best payoff a game can end with: ``frozen`` from then on (learning from the
    one-step rewards of eq. 12 only lost reached games there: measured). Otherwise ``learn``
    (:data:`FINETUNE` factors) as long as the mean of every :data:`FINETUNE_WINDOW`
    consecutive learning games stays within a margin of that level: :data:`FINETUNE_MARGIN`,
    or :data:`FINETUNE_SPREAD` standard errors of the difference of the two means if that is
    more (the probe games' spread stands for both).
    Once a window is worse, ``frozen``: the table as it was given, without learning, for the
    rest of the session. So fine-tuning cannot leave the invader much worse than the table it
    started from, whatever the world does to the one-step rewards it learns from; a false
    alarm costs only the gain.
    """
    k, p, w = len(payoffs), FINETUNE_PROBE, FINETUNE_WINDOW
    if k < p:
        return "probe"
    probe = np.asarray(payoffs[:p], dtype=np.float64)
    if np.mean(probe <= reached) >= FINETUNE_REACHING:
        return "frozen"
    spread = float(probe.std(ddof=1)) * math.sqrt(1.0 / p + 1.0 / w)
    limit = float(probe.mean()) + max(FINETUNE_MARGIN, FINETUNE_SPREAD * spread)
    for end in range(p + w, k + 1):
        if float(np.mean(payoffs[end - w : end])) > limit:
            return "frozen"
    return "learn"


def _log_row(
    k: int, epoch: int, f: StepFactors, phase: str, rec: GameRecord, wall: float
) -> dict[str, Any]:
    start = rec.trajectory[0]
    return {
        "game": k + 1,
        "payoff": float(rec.payoff),
        "outcome": rec.outcome,
        "phase": phase,
        # steps * dt, rounded off its float noise (15.290000000000001 -> 15.29) [s].
        "duration_s": round(rec.duration_s, 9),
        "steps": int(rec.steps),
        "epoch": epoch,
        "alpha": float(f.alpha),
        "gamma": float(f.gamma),
        "epsilon": float(f.epsilon),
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
    if config.qtable_init is None:
        rb = default_rule_base()
        q = np.zeros((rb.n_rules, rb.n_actions))
    else:
        q = np.array(load_init_table(config).q, dtype=np.float64, order="C")
    invader_rng, world_rng = _generators(config.seed)
    return _State(q, invader_rng, world_rng, [], None, 0.0)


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
        },
        "log": state.log,
        "last_game": None
        if last is None
        else {"outcome": last.outcome, "payoff": last.payoff, "steps": last.steps, "dt": last.dt},
        "wall_s": state.wall_s,
    }
    trajectory = np.zeros((0, 8)) if last is None else last.trajectory
    save_checkpoint(out / CHECKPOINT, payload, {"q": state.q, "last_trajectory": trajectory})


def _require_checkpoint(out: Path) -> None:
    if not (out / CHECKPOINT).is_file():
        where = (
            "does not exist" if not out.exists() else f"holds no session checkpoint ({CHECKPOINT})"
        )
        raise ConfigError(
            f"resume: nothing to resume, {out} {where}; start a new session without resume"
        )


def read_checkpoint(out: str | os.PathLike[str]) -> tuple[dict[str, Any], dict[str, np.ndarray]]:
    """Load and verify the session checkpoint in ``out``; :class:`ConfigError` if unusable."""
    out = Path(out)
    _require_checkpoint(out)
    path = out / CHECKPOINT
    try:
        payload, arrays = load_checkpoint(path)
    except CheckpointError as err:
        raise ConfigError(f"resume: cannot resume from {out}: {err}") from None
    if payload.get("kind") != CHECKPOINT_KIND or payload.get("version") != CHECKPOINT_VERSION:
        raise ConfigError(
            f"resume: {path} is not a version-{CHECKPOINT_VERSION} online-session checkpoint"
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
    differences = _differences(stored, config.to_dict())
    if differences:
        raise ConfigError(
            f"resume: the settings differ from the checkpoint's in {out}: "
            + "; ".join(differences)
            + ". Resume with the original settings, or start a new session in another directory"
        )
    try:
        q = arrays["q"]
        rb = default_rule_base()
        if q.dtype != np.float64 or q.shape != (rb.n_rules, rb.n_actions):
            raise ValueError(f"q has {q.dtype} shape {q.shape}")
        invader_rng = _restore_generator(payload["rng"]["invader"])
        world_rng = _restore_generator(payload["rng"]["world"])
        # Sessions logged before the schedules had phases learned in every game.
        log = [{"phase": "learn", **row} for row in payload["log"]]
        if payload["games_done"] != len(log) or len(log) > config.games:
            raise ValueError(f"games_done {payload['games_done']} vs {len(log)} log rows")
        last = payload["last_game"]
        record = None
        if last is not None:
            record = GameRecord(
                arrays["last_trajectory"],
                last["outcome"],
                last["payoff"],
                last["steps"],
                last["dt"],
            )
        wall = float(payload["wall_s"])
    except (KeyError, TypeError, ValueError) as err:
        raise ConfigError(f"resume: checkpoint in {out} is inconsistent ({err}), refused") from None
    return _State(np.ascontiguousarray(q), invader_rng, world_rng, log, record, wall)


def _restore_generator(state: dict[str, Any]) -> np.random.Generator:
    if state.get("bit_generator") != "PCG64":
        raise ValueError(f"unexpected bit generator {state.get('bit_generator')!r}")
    bits = np.random.PCG64()
    bits.state = state
    return np.random.Generator(bits)


def _differences(stored: Any, requested: Any) -> list[str]:
    """Human-readable list of the leaves where two JSON-ready configs differ, sorted by key."""
    lines = []
    for path, a, b in sorted(config_differences(stored, requested), key=lambda d: d[0]):
        name = ".".join(path)
        if a is MISSING or b is MISSING:
            lines.append(f"{name}: only in the {'request' if a is MISSING else 'checkpoint'}")
        else:
            lines.append(f"{name}: checkpoint has {a!r}, requested {b!r}")
    return lines


def _refuse_existing(out: Path) -> None:
    if out.exists() and not out.is_dir():
        raise ConfigError(f"out: {out} exists and is not a directory")
    if not out.exists():
        return
    present = [name for name in OWN_FILES if (out / name).exists()]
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
        f"out: {out} already holds {what}; resume it (resume=True, territory online --resume) "
        "or choose another directory"
    )


# -- evaluation of a fixed table (paper 7.1), for the reference level -------------------------


def evaluate_qtable(table: QTable, config: SessionConfig, games: int = 10) -> np.ndarray:
    """Payoffs [units] of ``games`` greedy games of a fixed ``table`` on the session's setup.

    The paper's sim-to-real check (7.1: a sim-trained table on the robots, 10 games): same
    backend, guard, starts and jitter as ``config``, ``alpha = gamma = epsilon = 0``, the
    table left unchanged. Its random streams are SeedSequence(seed) child 2, apart from the
    session's. The mean is the ``reference_level`` of :func:`run_session`.
    """
    check_int("games", games, 1)
    if table.defuzz != config.fql.defuzz:
        raise ConfigError(
            f"table: trained with defuzz={table.defuzz!r}, the session uses {config.fql.defuzz!r}"
        )
    root = np.random.SeedSequence(config.seed).spawn(3)[_EVALUATION_STREAM]
    return evaluate_on_setup(table, config, games, root).payoffs


def evaluate_on_setup(
    table: QTable,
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
    "SessionConfig",
    "SessionResult",
    "evaluate_on_setup",
    "evaluate_qtable",
    "load_init_table",
    "load_session_config",
    "read_checkpoint",
    "run_session",
    "session_backend",
    "session_summary",
]
