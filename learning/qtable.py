"""Table files of every learner: ``.npz`` with its arrays, rule base and metadata, checked on load.

Every file holds ``theta_centres``, ``d_centres``, ``actions`` (the rule base) and ``meta`` (a
JSON string: schema version, the learner and its version, the configuration that trained it,
seed, epoch count, ...); then the learner's arrays:

- ``fql`` (:class:`QTable`, the paper's learner): ``q`` (rules x actions) and the
  defuzzification in ``meta``; a file without ``learner`` is an FQL table;
- ``facl`` (:class:`ACTable`, the actor-critic): ``actor`` (a heading per rule [rad]) and
  ``critic`` (rules x heading sets), with the settings play needs (``meta["facl"]``: the held
  decisions, the critic's heading sets).

A file whose learner, version, keys, shapes or metadata do not fit is refused with a message
that names the file and what is wrong; it is never read silently into the wrong shape.
"""

from __future__ import annotations

import json
import os
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any, ClassVar

import numpy as np

from learning.facl import ACInvader, ACSchedule, FACLConfig
from learning.fql import DEFUZZ, FQLConfig, FQLInvader, StepFactors
from learning.fuzzy import RuleBase, default_rule_base
from learning.guard import ACGuard, FQLGuard
from sim.core.config import GameConfig
from sim.util import atomic
from sim.util.validate import ConfigError, choice_error

SCHEMA_VERSION = 1
"""Version of the file layout; bumped when it changes incompatibly."""
LEARNER_VERSIONS: dict[str, int] = {"fql": 1, "facl": 1}
"""The learners a table file may come from, with the version of each one's arrays."""
_RULE_BASE = ("theta_centres", "d_centres", "actions")
_LEARNER_ARRAYS = {"fql": ("q",), "facl": ("actor", "critic")}


class QTableError(ConfigError):
    """A Q-table file is missing, unreadable or does not fit."""


@dataclass(frozen=True)
class QTable:
    """A Q-table with what is needed to use it: rule base, defuzzification, provenance."""

    q: np.ndarray
    """``(n_rules, n_actions)`` float64 table, ``q[l, a]``."""
    rule_base: RuleBase = field(default_factory=default_rule_base)
    """Partitions and action set the rule indices refer to."""
    defuzz: str = "arithmetic"
    """Defuzzification the table was trained with (``arithmetic`` or ``circular``)."""
    meta: dict[str, Any] = field(default_factory=dict)
    """Provenance: training configuration, seed, epochs, guard, ..."""
    learner: ClassVar[str] = "fql"

    def __post_init__(self) -> None:
        expected = (self.rule_base.n_rules, self.rule_base.n_actions)
        if self.q.shape != expected:
            raise QTableError(f"q: shape {self.q.shape} does not fit the rule base {expected}")
        if self.defuzz not in DEFUZZ:
            raise QTableError(f"defuzz: {choice_error(self.defuzz, DEFUZZ)}")

    @classmethod
    def zeros(cls, defuzz: str = "arithmetic", rule_base: RuleBase | None = None) -> QTable:
        """A zero table (the paper's starting point: the invader acts at random)."""
        rb = rule_base or default_rule_base()
        return cls(np.zeros((rb.n_rules, rb.n_actions)), rb, defuzz)

    def greedy_factors(self) -> StepFactors:
        """Factors of greedy play (no learning, no exploring) with this table's defuzzification."""
        return FQLConfig(defuzz=self.defuzz).greedy()

    def greedy_invader(
        self, config: GameConfig, rng: np.random.Generator, compiled: bool = True
    ) -> FQLInvader:
        """An invader playing a copy of this table greedily; ``rng`` breaks ties between actions.

        ``compiled=False``: plain Python, the same numbers (one game plays faster so than
        numba loads).
        """
        return FQLInvader(
            self.q.copy(), self.rule_base, self.greedy_factors(), config, rng, compiled
        )

    def greedy_guard(self, config: GameConfig, rng: np.random.Generator) -> FQLGuard:
        """A guard playing a copy of this guard table greedily (docs/rules.md §7)."""
        frame = self.meta.get("frame", "relative")
        return FQLGuard(self.q.copy(), self.rule_base, self.greedy_factors(), config, rng, frame)


@dataclass(frozen=True)
class ACTable:
    """An actor-critic table (:mod:`learning.facl`) with its rule base, settings, provenance."""

    actor: np.ndarray
    """``(n_rules,)`` float64: each rule's desired heading [rad]."""
    critic: np.ndarray
    """``(n_rules, heading_sets)`` float64 state values."""
    facl: FACLConfig = field(default_factory=FACLConfig)
    """The learner's settings (held decisions and heading sets are needed to play)."""
    rule_base: RuleBase = field(default_factory=default_rule_base)
    """Partitions the rule indices refer to (the actions are not used)."""
    meta: dict[str, Any] = field(default_factory=dict)
    """Provenance: training configuration, seed, epochs, guard, ..."""
    learner: ClassVar[str] = "facl"

    def __post_init__(self) -> None:
        n = self.rule_base.n_rules
        if self.actor.shape != (n,) or self.critic.shape != (n, self.facl.heading_sets):
            raise QTableError(
                f"actor, critic: shapes {self.actor.shape}, {self.critic.shape} do not fit "
                f"{n} rules and {self.facl.heading_sets} heading sets"
            )

    def greedy_invader(
        self, config: GameConfig, rng: np.random.Generator, compiled: bool = True
    ) -> ACInvader:
        """An invader playing copies of these tables, no exploring (``rng`` is not drawn).

        ``compiled=False``: plain Python, the same numbers.
        """
        return ACInvader(
            self.actor.copy(),
            self.critic.copy(),
            self.rule_base,
            self.facl.greedy(),
            config,
            rng,
            compiled,
        )

    def greedy_guard(self, config: GameConfig, rng: np.random.Generator) -> ACGuard:
        """A guard playing copies of these guard tables, no exploring (docs/rules.md §7)."""
        return ACGuard(
            self.actor.copy(),
            self.critic.copy(),
            self.rule_base,
            self.facl.greedy(),
            config,
            rng,
            self.meta.get("frame", "relative"),
        )


Table = QTable | ACTable
"""A table of any learner: each plays greedily through ``greedy_invader(config, rng)``."""


def save_qtable(path: str | os.PathLike[str], table: Table) -> None:
    """Write ``table`` (of any learner) to ``path`` (``.npz``) atomically."""
    meta: dict[str, Any] = {
        "schema_version": SCHEMA_VERSION,
        "learner": table.learner,
        "learner_version": LEARNER_VERSIONS[table.learner],
        **table.meta,
    }
    if isinstance(table, QTable):
        meta["defuzz"] = table.defuzz
        arrays = {"q": table.q}
    else:
        meta["facl"] = asdict(table.facl)
        arrays = {"actor": table.actor, "critic": table.critic}
    with atomic.atomic_path(path, suffix=".npz") as tmp:
        with open(tmp, "wb") as fh:
            np.savez(
                fh,
                **{k: np.ascontiguousarray(v, dtype=np.float64) for k, v in arrays.items()},
                theta_centres=table.rule_base.theta_centres,
                d_centres=table.rule_base.d_centres,
                actions=table.rule_base.actions,
                meta=np.array(json.dumps(meta, sort_keys=True)),
            )


def check_game_rule_base(rb: RuleBase, where: str) -> None:
    """Raise :class:`QTableError` unless ``rb`` is the game's rule base (docs/rules.md §3)."""
    game = default_rule_base()
    same = all(
        getattr(rb, a).shape == getattr(game, a).shape
        and np.array_equal(getattr(rb, a), getattr(game, a))
        for a in ("theta_centres", "d_centres", "actions")
    )
    if not same:
        raise QTableError(
            f"{where}: shape {(rb.n_rules, rb.n_actions)} over other fuzzy partitions; the "
            f"game's rule base (docs/rules.md §3) needs {(game.n_rules, game.n_actions)}"
        )


def load_qtable(
    path: str | os.PathLike[str], any_rule_base: bool = False, role: str = "invader"
) -> Table:
    """Read and check a table file of any learner; raise :class:`QTableError` naming the misfit.

    The table must be over the game's rule base (docs/rules.md §3: 9 x 5 x 5 rules, the eight
    headings), as every command plays it; ``any_rule_base`` reads other partitions too.
    ``role`` is the side the caller plays it on: a file records its side (``meta["role"]``,
    ``invader`` when absent) and a table of the other side is refused.
    """
    where = f"Q-table {Path(path)}"
    arrays = atomic.read_npz(path, "Q-table", (*_RULE_BASE, "meta"), QTableError)
    meta_text = str(arrays.pop("meta"))
    meta = atomic.json_object(meta_text, f"{where}: metadata", QTableError)
    version = meta.get("schema_version")
    if version != SCHEMA_VERSION:
        raise QTableError(
            f"{where}: schema_version {version!r} is not supported (expected {SCHEMA_VERSION})"
        )
    file_role = meta.get("role", "invader")
    if file_role != role:
        raise QTableError(
            f"{where}: a table of the {file_role}, where one of the {role} is expected"
        )
    learner = meta.get("learner", "fql")
    if learner not in LEARNER_VERSIONS:
        raise QTableError(
            f"{where}: learner {learner!r} is unknown; this version plays "
            f"{', '.join(LEARNER_VERSIONS)}"
        )
    learner_version = meta.get("learner_version", 1)
    if learner_version != LEARNER_VERSIONS[learner]:
        raise QTableError(
            f"{where}: {learner} version {learner_version!r} is not supported "
            f"(expected {LEARNER_VERSIONS[learner]})"
        )
    missing = [k for k in _LEARNER_ARRAYS[learner] if k not in arrays]
    if missing:
        raise QTableError(f"{where}: missing {', '.join(missing)} (a {learner} table needs it)")
    for name in _RULE_BASE:
        a = arrays[name]
        if a.ndim != 1 or a.size < 2 or a.dtype.kind != "f" or not np.all(np.isfinite(a)):
            raise QTableError(f"{where}: {name} must be a finite 1-d float array")
    for name in ("theta_centres", "d_centres"):
        if np.any(np.diff(arrays[name]) <= 0):
            raise QTableError(f"{where}: {name} must be strictly increasing")
    rb = RuleBase(arrays["theta_centres"], arrays["d_centres"], arrays["actions"])
    for name in _LEARNER_ARRAYS[learner]:
        if arrays[name].dtype != np.float64:
            raise QTableError(f"{where}: {name} has {arrays[name].dtype} values; float64 needed")
        if not np.all(np.isfinite(arrays[name])):
            raise QTableError(f"{where}: {name} holds non-finite values")
    if not any_rule_base:
        check_game_rule_base(rb, where)
    extra = {
        k: v
        for k, v in meta.items()
        if k not in ("schema_version", "defuzz", "learner", "learner_version", "facl")
    }
    if learner == "facl":
        return _ac_table(arrays, rb, meta, extra, where)
    q = arrays["q"]
    expected = (rb.n_rules, rb.n_actions)
    if q.shape != expected:
        raise QTableError(
            f"{where}: q has {q.dtype} shape {q.shape}; its partitions need float64 {expected}"
        )
    defuzz = meta.get("defuzz")
    if defuzz not in DEFUZZ:
        raise QTableError(f"{where}: defuzz {defuzz!r} is not one of {', '.join(DEFUZZ)}")
    return QTable(np.ascontiguousarray(q), rb, defuzz, extra)


def _ac_table(arrays, rb: RuleBase, meta: dict, extra: dict, where: str) -> ACTable:
    settings = meta.get("facl")
    if not isinstance(settings, dict) or not isinstance(settings.get("schedule"), dict):
        raise QTableError(f"{where}: metadata facl must be the learner's settings (an object)")
    try:
        facl = FACLConfig(
            **{**settings, "schedule": ACSchedule(**settings["schedule"])}  # type: ignore[arg-type]
        )
    except (TypeError, ConfigError) as err:
        raise QTableError(f"{where}: metadata facl: {err}") from None
    actor, critic = arrays["actor"], arrays["critic"]
    if actor.shape != (rb.n_rules,) or critic.shape != (rb.n_rules, facl.heading_sets):
        raise QTableError(
            f"{where}: actor, critic have shapes {actor.shape}, {critic.shape}; its partitions "
            f"and {facl.heading_sets} heading sets need ({rb.n_rules},), "
            f"({rb.n_rules}, {facl.heading_sets})"
        )
    return ACTable(np.ascontiguousarray(actor), np.ascontiguousarray(critic), facl, rb, extra)
