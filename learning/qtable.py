"""Q-table files: ``.npz`` with the table, its rule base and metadata, checked on load.

Keys: ``q`` (rules x actions), ``theta_centres``, ``d_centres``, ``actions`` and ``meta``
(a JSON string: schema version, defuzzification, the configuration that trained it, seed,
epoch count, ...). A file whose keys, shapes or metadata do not fit is refused with a message
that names the file and what is wrong; it is never read silently into the wrong shape.
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from learning.fql import DEFUZZ, FQLConfig, FQLInvader, StepFactors
from learning.fuzzy import RuleBase, default_rule_base
from sim import atomic
from sim.config import GameConfig
from sim.validate import ConfigError, choice_error

SCHEMA_VERSION = 1
"""Version of the file layout; bumped when it changes incompatibly."""
_ARRAYS = ("q", "theta_centres", "d_centres", "actions")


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

    def greedy_invader(self, config: GameConfig, rng: np.random.Generator) -> FQLInvader:
        """An invader playing a copy of this table greedily; ``rng`` breaks ties between actions."""
        return FQLInvader(self.q.copy(), self.rule_base, self.greedy_factors(), config, rng)


def save_qtable(path: str | os.PathLike[str], table: QTable) -> None:
    """Write ``table`` to ``path`` (``.npz``) atomically."""
    meta = {"schema_version": SCHEMA_VERSION, "defuzz": table.defuzz, **table.meta}
    with atomic.atomic_path(path, suffix=".npz") as tmp:
        with open(tmp, "wb") as fh:
            np.savez(
                fh,
                q=np.ascontiguousarray(table.q, dtype=np.float64),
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


def load_qtable(path: str | os.PathLike[str], any_rule_base: bool = False) -> QTable:
    """Read and check a Q-table file; raise :class:`QTableError` naming what does not fit.

    The table must be over the game's rule base (docs/rules.md §3: 9 x 5 x 5 rules, the eight
    headings), as every command plays it; ``any_rule_base`` reads other partitions too.
    """
    where = f"Q-table {Path(path)}"
    arrays = atomic.read_npz(path, "Q-table", (*_ARRAYS, "meta"), QTableError)
    meta_text = str(arrays.pop("meta"))
    meta = atomic.json_object(meta_text, f"{where}: metadata", QTableError)
    version = meta.get("schema_version")
    if version != SCHEMA_VERSION:
        raise QTableError(
            f"{where}: schema_version {version!r} is not supported (expected {SCHEMA_VERSION})"
        )
    for name in ("theta_centres", "d_centres", "actions"):
        a = arrays[name]
        if a.ndim != 1 or a.size < 2 or a.dtype.kind != "f" or not np.all(np.isfinite(a)):
            raise QTableError(f"{where}: {name} must be a finite 1-d float array")
    for name in ("theta_centres", "d_centres"):
        if np.any(np.diff(arrays[name]) <= 0):
            raise QTableError(f"{where}: {name} must be strictly increasing")
    rb = RuleBase(arrays["theta_centres"], arrays["d_centres"], arrays["actions"])
    q = arrays["q"]
    expected = (rb.n_rules, rb.n_actions)
    if q.dtype != np.float64 or q.shape != expected:
        raise QTableError(
            f"{where}: q has {q.dtype} shape {q.shape}; its partitions need float64 {expected}"
        )
    if not np.all(np.isfinite(q)):
        raise QTableError(f"{where}: q holds non-finite values")
    if not any_rule_base:
        check_game_rule_base(rb, where)
    defuzz = meta.get("defuzz")
    if defuzz not in DEFUZZ:
        raise QTableError(f"{where}: defuzz {defuzz!r} is not one of {', '.join(DEFUZZ)}")
    extra = {k: v for k, v in meta.items() if k not in ("schema_version", "defuzz")}
    return QTable(np.ascontiguousarray(q), rb, defuzz, extra)
