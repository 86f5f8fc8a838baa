"""What defines an online session: :class:`SessionConfig` and its schedules of learning.

A session's config is its identity: equal configs give identical sessions, a resumed session
must have the config it was started with, and the config is stored in the session's
directory, its checkpoint and its Q-table's metadata. The learning factors of each game come
from here: the paper's eq. (13) schedule, or the fine-tuning schedule of
:func:`finetune_phase`.
"""

from __future__ import annotations

import json
import math
from dataclasses import MISSING, asdict, dataclass, field, fields, replace
from pathlib import Path
from typing import Any

import numpy as np

from learning.experiments.infra.checkpoint import file_sha256
from learning.facl import ACFactors, ACSchedule, FACLConfig
from learning.fql import FQLConfig, LearningSchedule, StepFactors
from learning.guard import FRAMES
from learning.presets import GUARD_PRESETS, LEARNER_PRESETS
from learning.qtable import ACTable, QTableError, Table, load_qtable
from learning.train.config import LEARNERS
from sim.core.config import DEFAULT_GUARD_START, DEFAULT_INVADER_START, GameConfig
from sim.core.policies import FIXED_INVADERS, GUARDS
from sim.core.rules import check_starts
from sim.physics import PhysicsParams
from sim.registry import BACKENDS
from sim.team.rules import TEAM_GUARDS, parse_teams
from sim.util.limits import MAX_GAMES, MAX_SEED
from sim.util.validate import ConfigError, check_choice, check_int, check_keys

LEARN_SIDES = ("invader", "guard", "both")
"""Who learns in a session (:attr:`SessionConfig.learn`): the invader against a fixed guard (the
paper's), the guard against a fixed invader, or both sides from the same games."""
GUARD_FIELDS = (
    "learn",
    "invader",
    "frame",
    "guard_fql",
    "guard_facl",
    "guard_qtable_init",
    "guard_qtable_init_sha256",
)
"""The fields of a learning guard; an invader's session leaves them out of its files."""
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
    learner: str = "fql"
    """Which learner plays and learns: ``fql`` (the paper's) or ``facl`` (the actor-critic)."""
    fql: FQLConfig = field(default_factory=FQLConfig)
    """The FQL learner: schedule of eq. (13), reward weights, defuzzification."""
    facl: FACLConfig = field(default_factory=FACLConfig)
    """The actor-critic's settings; its schedule decays per game (``learner="facl"``)."""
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
    teams: str = "1v1"
    """``NvM``: ``N`` invaders sharing the one learning table against the ``M`` guards of a
    guard team (docs/rules.md §6), every game from the team's default starts (the two start
    fields are then unused)."""
    learn: str = "invader"
    """Who learns (:data:`LEARN_SIDES`): ``invader`` against the fixed :attr:`guard`;
    ``guard`` (docs/rules.md §7) against the fixed :attr:`invader` (then :attr:`guard` is
    unused); ``both`` from the same games, each side with its own generator. The guard's learner
    is :attr:`learner`, with the settings :attr:`guard_fql` / :attr:`guard_facl`."""
    invader: str = "ne"
    """The fixed invader a learning guard plays against (``learn="guard"``)."""
    frame: str = "relative"
    """A learning guard's actions: headings ``relative`` to its bearing to the invader, or
    ``global`` (docs/rules.md §7)."""
    guard_fql: FQLConfig = field(default_factory=lambda: GUARD_PRESETS["paper"]().fql)
    """The FQL guard's settings (the ``paper`` guard preset's); its schedule decays per game."""
    guard_facl: FACLConfig = field(default_factory=lambda: GUARD_PRESETS["improved"]().facl)
    """The actor-critic guard's settings (the ``improved`` guard preset's); decays per game."""
    guard_qtable_init: str | None = None
    """Guard table file to start the learning guard from (warm start); ``None``: fresh tables
    (zero: the actor-critic's zero actor is the irrational guard). Stored as an absolute path."""
    guard_qtable_init_sha256: str | None = None
    """sha256 of ``guard_qtable_init``; computed from the file when not given."""

    def __post_init__(self) -> None:
        check_choice("guard", self.guard, GUARDS)
        parse_teams(self.teams)
        if self.teams != "1v1" and self.guard not in TEAM_GUARDS:
            raise ConfigError(
                f"guard: a team game takes one of {', '.join(TEAM_GUARDS)}, got {self.guard!r}"
            )
        check_choice("backend", self.backend, BACKENDS)
        check_int("games", self.games, 1, MAX_GAMES)
        check_int("seed", self.seed, 0, MAX_SEED)
        check_int("first_epoch", self.first_epoch, 0)
        if not isinstance(self.decay, bool):
            raise ConfigError(f"decay: must be True or False, got {self.decay!r}")
        check_choice("schedule", self.schedule, ONLINE_SCHEDULES)
        check_choice("learner", self.learner, LEARNERS)
        if self.learner != "fql" and self.schedule != "paper":
            raise ConfigError(f"schedule: {self.schedule} is for the fql learner; facl: paper")
        if self.schedule == "finetune" and self.qtable_init is None:
            raise ConfigError(
                "schedule: finetune refines a trained table; give one to start from "
                "(qtable_init, territory online --qtable-init FILE)"
            )
        kinds = (("fql", FQLConfig), ("facl", FACLConfig), ("physics", PhysicsParams))
        for name, kind in (*kinds, ("game", GameConfig)):
            if not isinstance(getattr(self, name), kind):
                raise ConfigError(f"{name}: must be a {kind.__name__}")
        starts = check_starts(self.game, self.invader_start, self.guard_start)
        for name, pose in zip(("invader_start", "guard_start"), starts, strict=True):
            object.__setattr__(self, name, tuple(pose))
        self._check_guard_fields()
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

    def _check_guard_fields(self) -> None:
        # The learning guard's fields: checked, and its warm-start table read, before anything runs.
        check_choice("learn", self.learn, LEARN_SIDES)
        check_choice("invader", self.invader, FIXED_INVADERS)
        check_choice("frame", self.frame, FRAMES)
        for name, kind in (("guard_fql", FQLConfig), ("guard_facl", FACLConfig)):
            if not isinstance(getattr(self, name), kind):
                raise ConfigError(f"{name}: must be a {kind.__name__}")
        if self.learn == "invader":
            default = SessionConfig.__dataclass_fields__
            for name in GUARD_FIELDS[1:]:
                value = default[name].default
                if value is MISSING:
                    value = default[name].default_factory()
                if getattr(self, name) != value:
                    raise ConfigError(f"{name}: only with learn guard or both")
            return
        if self.teams != "1v1":
            raise ConfigError(f"learn: {self.learn} (a learning guard) only with teams 1v1")
        if self.schedule != "paper":
            raise ConfigError(f"schedule: {self.schedule} only with learn invader; paper")
        if self.learn == "guard" and self.qtable_init is not None:
            raise ConfigError("qtable_init: the invader does not learn with learn guard")
        if self.learn == "both" and self.invader != "ne":
            raise ConfigError("invader: only with learn guard (both sides learn here)")
        if self.guard_qtable_init is None:
            if self.guard_qtable_init_sha256 is not None:
                raise ConfigError("guard_qtable_init_sha256: given without guard_qtable_init")
            return
        if not isinstance(self.guard_qtable_init, (str, Path)):
            raise ConfigError(
                f"guard_qtable_init: must be a file path, got {self.guard_qtable_init!r}"
            )
        object.__setattr__(self, "guard_qtable_init", str(Path(self.guard_qtable_init).resolve()))
        if self.guard_qtable_init_sha256 is None:
            load_guard_init_table(self, check_digest=False)
            digest = file_sha256(self.guard_qtable_init)
            object.__setattr__(self, "guard_qtable_init_sha256", digest)

    @property
    def learns_invader(self) -> bool:
        """The invader learns in this session (``learn`` is ``invader`` or ``both``)."""
        return self.learn != "guard"

    @property
    def learns_guard(self) -> bool:
        """The guard learns in this session (``learn`` is ``guard`` or ``both``)."""
        return self.learn != "invader"

    def guard_factors(self, k: int) -> StepFactors | ACFactors:
        """The learning guard's factors of game ``k = 0, 1, ...``: its schedule at :meth:`epoch`."""
        if self.learner == "facl":
            return self.guard_facl.factors(self.epoch(k))
        return self.guard_fql.factors(self.epoch(k))

    def epoch(self, k: int) -> int:
        """Epoch ``j`` of eq. (13) for game ``k = 0, 1, ...`` of the session."""
        return self.first_epoch + k if self.decay else self.first_epoch

    def factors(self, k: int) -> StepFactors | ACFactors:
        """Learning factors of game ``k = 0, 1, ...`` when it learns.

        The :attr:`schedule` at :meth:`epoch`; :meth:`game_plan` says whether it learns.
        """
        if self.learner == "facl":
            return self.facl.factors(self.epoch(k))
        if self.schedule == "finetune":
            return replace(self.fql, schedule=FINETUNE).factors(self.epoch(k))
        return self.fql.factors(self.epoch(k))

    def game_plan(self, k: int, payoffs: list[float]) -> tuple[StepFactors | ACFactors, str]:
        """Factors and phase of game ``k`` after games that scored ``payoffs`` [units].

        ``paper`` learns in every game; ``finetune`` follows :func:`finetune_phase` (its
        ``probe`` and ``frozen`` games play greedily without learning).
        """
        if self.schedule != "finetune":
            return self.factors(k), "learn"
        phase = finetune_phase(payoffs, self.game.territory_radius)
        return (self.factors(k) if phase == "learn" else self.fql.greedy()), phase

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready form (``session.json``, the checkpoint, the Q-table's metadata).

        ``teams`` appears only when it is not ``1v1``, the learning guard's fields
        (:data:`GUARD_FIELDS`) only when the guard learns, the physics ``engine`` only when it
        is not PyBullet: an invader's 1v1 session's files on PyBullet stay as they were.
        """
        data = asdict(self)
        if self.teams == "1v1":
            del data["teams"]
        if self.physics.engine == "pybullet":
            del data["physics"]["engine"]
        if self.learn == "invader":
            for name in GUARD_FIELDS:
                del data[name]
        return _json_normal(data)

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> SessionConfig:
        """Inverse of :meth:`to_dict`; raises :class:`ConfigError` on unknown or bad fields."""
        try:
            d = dict(data)
            _no_unknown(cls, d, "")
            for name in ("fql", "guard_fql"):
                if name in d or name == "fql":
                    d[name] = _fql_from_dict(d.get(name, {}), f"{name}.")
            for name in ("facl", "guard_facl"):
                if name in d or name == "facl":
                    d[name] = _facl_from_dict(d.get(name, {}), f"{name}.")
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


def _fql_from_dict(data: dict[str, Any], prefix: str) -> FQLConfig:
    fql = dict(data)
    _no_unknown(FQLConfig, fql, prefix)
    if "schedule" in fql:
        _no_unknown(LearningSchedule, fql["schedule"], f"{prefix}schedule.")
        fql["schedule"] = LearningSchedule(**fql["schedule"])
    return FQLConfig(**fql)


def _facl_from_dict(data: dict[str, Any], prefix: str) -> FACLConfig:
    facl = dict(data)
    _no_unknown(FACLConfig, facl, prefix)
    if "schedule" in facl:
        _no_unknown(ACSchedule, facl["schedule"], f"{prefix}schedule.")
        facl["schedule"] = ACSchedule(**facl["schedule"])
    return FACLConfig(**facl)


def _no_unknown(cls: type, data: dict[str, Any], prefix: str) -> None:
    check_keys("session config", data, [f.name for f in fields(cls)], prefix)


def _json_normal(obj: Any) -> Any:
    # Through JSON and back: tuples become lists, as they come back from a file.
    return json.loads(json.dumps(obj))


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


ONLINE_AC_SCHEDULE = ACSchedule(sigma_decay=0.97)
"""The actor-critic's online schedule: its training step sizes, exploration decaying 0.97 a
game (0.6 rad at game 1, 0.03 at game 100) instead of the training schedule's 0.995 per epoch;
chosen over replicate sessions on the robots (its seeds: ``learning.presets.TUNING``)."""
ONLINE_PRESETS: dict[str, dict[str, Any]] = {
    "paper": {"learner": "fql"},
    "improved": {"learner": "facl", "facl": FACLConfig(schedule=ONLINE_AC_SCHEDULE)},
}
"""Learners for a session: ``paper``, the paper's FQL with eq. (13) per game; ``improved``,
the actor-critic with :data:`ONLINE_AC_SCHEDULE`."""


def load_init_table(config: SessionConfig, check_digest: bool = True) -> Table:
    """Load and check the warm-start table of ``config`` (raises :class:`ConfigError`).

    It must come from the session's learner and fit its rule base and settings
    (defuzzification; held decisions and heading sets); with ``check_digest`` its sha256 must
    still be the one recorded in the config.
    """
    path = config.qtable_init
    if path is None:
        raise ConfigError("qtable_init: the session starts from a zero table")
    try:
        table = load_qtable(path)
    except QTableError as err:
        raise ConfigError(f"qtable_init: {err}") from None
    if table.learner != config.learner:
        raise ConfigError(
            f"qtable_init: {path} was made by the {table.learner} learner; the session's "
            f"learner is {config.learner} (territory online --preset "
            f"{LEARNER_PRESETS[table.learner]})"
        )
    _check_init_fit(
        table, path, config.facl, config.fql, check_digest, config.qtable_init_sha256,
        field="qtable_init", user="the session uses", fql_name="fql",
    )  # fmt: skip
    return table


def load_guard_init_table(config: SessionConfig, check_digest: bool = True) -> Table:
    """Load and check the learning guard's warm-start table of ``config`` (:class:`ConfigError`).

    It must be a guard's table (its file records the role), from the session's learner, in the
    session's frame, and fit the guard's settings (defuzzification; held decisions and heading
    sets); with ``check_digest`` its sha256 must still be the one recorded in the config.
    """
    path = config.guard_qtable_init
    if path is None:
        raise ConfigError("guard_qtable_init: the guard starts from fresh tables")
    try:
        table = load_qtable(path, role="guard")
    except QTableError as err:
        raise ConfigError(f"guard_qtable_init: {err}") from None
    if table.learner != config.learner:
        raise ConfigError(
            f"guard_qtable_init: {path} was made by the {table.learner} learner; the session's "
            f"learner is {config.learner}"
        )
    frame = table.meta.get("frame", "relative")
    if frame != config.frame:
        raise ConfigError(
            f"guard_qtable_init: {path} plays the {frame} frame; the session's is {config.frame}"
        )
    _check_init_fit(
        table, path, config.guard_facl, config.guard_fql, check_digest,
        config.guard_qtable_init_sha256, field="guard_qtable_init",
        user="the session's guard uses", fql_name="guard_fql",
    )  # fmt: skip
    return table


def _check_init_fit(
    table: Table,
    path: str,
    facl: FACLConfig,
    fql: FQLConfig,
    check_digest: bool,
    sha256: str | None,
    *,
    field: str,
    user: str,
    fql_name: str,
) -> None:
    # A warm-start table of the side's learner fits the side's settings: its held decisions
    # and heading sets (actor-critic) or its defuzzification (FQL); and it is the file whose
    # digest was recorded. ``field`` names the config field in the error, ``user`` the side.
    if isinstance(table, ACTable):
        mine = (facl.hold, facl.heading_sets)
        if (table.facl.hold, table.facl.heading_sets) != mine:
            raise ConfigError(
                f"{field}: {path} holds decisions {table.facl.hold} steps over "
                f"{table.facl.heading_sets} heading sets; {user} {mine[0]} and {mine[1]}"
            )
    elif table.defuzz != fql.defuzz:
        raise ConfigError(
            f"{field}: {path} was trained with defuzz={table.defuzz!r}, but the session "
            f"uses {fql_name}.defuzz={fql.defuzz!r}"
        )
    if check_digest and file_sha256(path) != sha256:
        raise ConfigError(f"{field}: {path} changed since its sha256 was recorded")
