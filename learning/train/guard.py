"""Train-test runs of the learning guard, alone or with a learning invader (docs/rules.md §7).

As the invader's runs (:mod:`learning.train.invader`): a *simulation* starts from fresh tables and
plays ``epochs`` epochs, each one training game from the region's random starts and one greedy
test game from the fixed test starts. With ``learn="guard"`` the guard learns against a fixed
invader (``ne``, ``straight``, ``ne-r``); with ``learn="both"`` the invader learns too, from
the same games. Each side draws from its own stream (children of the simulation's seed), so a
frozen side and a best response trained against it (:func:`best_response`) are reproducible.

The guard's fresh tables are zero, so what a fresh guard does is its frame's: in the relative
frame the actor-critic's zero actor is the irrational guard (its prior, as the invader's actor
starts towards the territory), in the radius-aware frame ``optimal-r``, in the global frame
heading 0 (no strategy); FQL's zero table breaks its ties at random, as the invader's does.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np

from learning.facl import ACFactors, ACSchedule, FACLConfig
from learning.fql import FQLConfig, LearningSchedule, StepFactors
from learning.fuzzy import RuleBase, default_rule_base
from learning.guard import FRAMES
from learning.kernels.guard import LEARNING_INVADER, PairGames
from learning.kernels.pair import CompiledGames
from learning.qtable import ACTable, QTable, Table
from learning.train.config import LEARNERS, check_budget, learner_factors, learner_label
from sim.core.config import DEFAULT_GUARD_START, DEFAULT_INVADER_START, GameConfig
from sim.core.policies import FIXED_INVADERS, GUARDS, Pose
from sim.core.record import GameRecord
from sim.core.starts import TrainingRegion
from sim.util.validate import check_choice

LEARN = ("guard", "both")
"""Who learns in a guard training run: the guard against a fixed invader, or both sides."""
_INVADER_STREAM = 1 << 21
"""Spawn index of a simulation's invader stream (the guard draws from the simulation's own)."""
GUARD_FACL = FACLConfig(init="zero", hold=100)
"""The actor-critic guard's default settings: a zero actor (the irrational guard), decisions
held 1 s. The ``improved`` guard preset (:mod:`learning.presets`) refines the schedule."""


def _table_dict(data: dict[str, Any]) -> tuple[FQLConfig, FACLConfig]:
    fql = dict(data["fql"])
    fql["schedule"] = LearningSchedule(**fql["schedule"])
    facl = dict(data["facl"])
    facl["schedule"] = ACSchedule(**facl["schedule"])
    return FQLConfig(**fql), FACLConfig(**facl)


@dataclass(frozen=True)
class GuardTrainingConfig:
    """Everything that defines a guard training run; equal configs give equal runs."""

    learn: str = "guard"
    """``guard``: the guard learns against :attr:`invader`; ``both``: the invader learns too."""
    invader: str = "ne"
    """The fixed invader the guard trains and is tested against (``learn="guard"``)."""
    learner: str = "fql"
    """Both sides' learner: ``fql`` or ``facl``."""
    runs: int = 10
    """Independent simulations [-]."""
    epochs: int = 400
    """Epochs per simulation [-]."""
    seed: int = 0
    """Root of the simulations' ``SeedSequence``."""
    fql: FQLConfig = field(default_factory=FQLConfig)
    """The FQL guard's settings."""
    facl: FACLConfig = GUARD_FACL
    """The actor-critic guard's settings."""
    frame: str = "relative"
    """How the guard's actions are read (:data:`learning.guard.FRAMES`): ``relative`` to its
    bearing to the invader, ``global``, or ``radius-aware`` (relative to its bearing to ``M*``).
    The actor-critic guard's angle input looks at ``facl.inputs`` (the territory, ``P*`` or
    ``M*``, :func:`sim.core.inputs.guard_aimed_inputs`)."""
    invader_fql: FQLConfig = field(default_factory=FQLConfig)
    """The learning invader's FQL settings (``learn="both"``)."""
    invader_facl: FACLConfig = field(default_factory=FACLConfig)
    """The learning invader's actor-critic settings (``learn="both"``)."""
    region: TrainingRegion = field(default_factory=TrainingRegion)
    """Training start region."""
    test_invader: tuple[float, float] = DEFAULT_INVADER_START
    """Test-game invader start [units]."""
    test_guard: tuple[float, float] = DEFAULT_GUARD_START
    """Test-game guard start [units]."""
    preset: str = "paper"
    """Name of the preset these settings came from (documentation only)."""

    def __post_init__(self) -> None:
        check_choice("learn", self.learn, LEARN)
        check_choice("invader", self.invader, FIXED_INVADERS)
        check_choice("learner", self.learner, LEARNERS)
        check_choice("frame", self.frame, FRAMES)
        check_budget(self.runs, self.epochs, self.seed)

    @property
    def label(self) -> str:
        """``FQL`` or ``actor-critic``."""
        return learner_label(self.learner)

    def guard_factors(self, j: int | None) -> StepFactors | ACFactors:
        """The guard's factors of training epoch ``j`` (``None``: of a test game)."""
        return learner_factors(self.learner, self.fql, self.facl, j)

    def guard_greedy(self) -> StepFactors | ACFactors:
        """The guard's factors of a test game."""
        return self.guard_factors(None)

    def invader_factors(self, j: int | None) -> StepFactors | ACFactors:
        """The learning invader's factors of training epoch ``j`` (``None``: of a test game)."""
        return learner_factors(self.learner, self.invader_fql, self.invader_facl, j)

    def invader_greedy(self) -> StepFactors | ACFactors:
        """The learning invader's factors of a test game."""
        return self.invader_factors(None)

    def new_guard_tables(self, rb: RuleBase) -> tuple[np.ndarray, ...]:
        """Fresh guard tables: ``(q,)`` zero, or the actor-critic's ``(actor, critic)``."""
        if self.learner == "fql":
            return (np.zeros((rb.n_rules, rb.n_actions)),)
        return self.facl.new_tables(rb)

    def new_invader_tables(self, rb: RuleBase) -> tuple[np.ndarray, ...]:
        """Fresh invader tables, as :meth:`learning.train.config.TrainingConfig.new_tables`."""
        if self.learner == "fql":
            return (np.zeros((rb.n_rules, rb.n_actions)),)
        return self.invader_facl.new_tables(rb)

    def games(self, game: GameConfig | None = None) -> PairGames:
        """A compiled player for this run's games."""
        sets = (self.facl.heading_sets, self.invader_facl.heading_sets)
        return PairGames(self.learner, sets, game or GameConfig())

    def guard_table(self, tables: tuple[np.ndarray, ...], meta: dict[str, Any]) -> Table:
        """The guard's tables as a table file's :class:`QTable` / :class:`ACTable` (role guard)."""
        meta = {**meta, "role": "guard", "frame": self.frame}
        if self.learner == "fql":
            return QTable(tables[0], defuzz=self.fql.defuzz, meta=meta)
        return ACTable(tables[0], tables[1], self.facl, meta=meta)

    def invader_table(self, tables: tuple[np.ndarray, ...], meta: dict[str, Any]) -> Table:
        """The learning invader's tables as a table file's object (role invader)."""
        if self.learner == "fql":
            return QTable(tables[0], defuzz=self.invader_fql.defuzz, meta=meta)
        return ACTable(tables[0], tables[1], self.invader_facl, meta=meta)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready form (stored in the tables' metadata)."""
        return asdict(self)

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> GuardTrainingConfig:
        """Inverse of :meth:`to_dict`."""
        fql, facl = _table_dict(data)
        ifql, ifacl = _table_dict({"fql": data["invader_fql"], "facl": data["invader_facl"]})
        region = {k: tuple(v) if isinstance(v, list) else v for k, v in data["region"].items()}
        return cls(
            **{
                **data,
                "fql": fql,
                "facl": facl,
                "invader_fql": ifql,
                "invader_facl": ifacl,
                "region": TrainingRegion(**region),
                "test_invader": tuple(data["test_invader"]),
                "test_guard": tuple(data["test_guard"]),
            }
        )


@dataclass
class GuardSimulation:
    """One guard simulation: its learning curve and final tables."""

    index: int
    test_payoffs: np.ndarray
    """Test payoff after each epoch [units]."""
    test_outcomes: np.ndarray
    """Outcome code of each test game."""
    guard: tuple[np.ndarray, ...]
    """The guard's final tables."""
    invader: tuple[np.ndarray, ...] | None
    """The learning invader's final tables (``learn="both"``), else None."""
    final_test: GameRecord
    """The last epoch's test game."""
    steps: int
    """Control steps played [-]."""
    snapshots: list[Snapshot] = field(default_factory=list)
    """Both sides' tables at a few epochs of the run (``snapshots`` of the run), oldest first."""


@dataclass(frozen=True)
class Snapshot:
    """Both learners' tables after ``epoch`` epochs of a co-learning run (0: before any)."""

    epoch: int
    guard: tuple[np.ndarray, ...]
    invader: tuple[np.ndarray, ...]


def snapshot_epochs(epochs: int, points: int) -> tuple[int, ...]:
    """``points + 1`` epoch counts evenly spaced from 0 to ``epochs`` (fewer if they coincide)."""
    if points < 1:
        return ()
    return tuple(int(v) for v in np.unique(np.rint(np.linspace(0, epochs, points + 1))))


def simulation_streams(
    seed: np.random.SeedSequence,
) -> tuple[np.random.Generator, np.random.Generator]:
    """The guard's (and the starts') generator and the invader's, from one simulation seed."""
    child = np.random.SeedSequence(seed.entropy, spawn_key=(*seed.spawn_key, _INVADER_STREAM))
    return np.random.Generator(np.random.PCG64(seed)), np.random.Generator(np.random.PCG64(child))


def run_guard_simulation(
    config: GuardTrainingConfig,
    index: int,
    seed: np.random.SeedSequence,
    game: GameConfig | None = None,
    snapshots: int = 0,
) -> GuardSimulation:
    """Simulation ``index`` of a guard training run, from its own seed sequence.

    With both sides learning, ``snapshots`` > 0 keeps copies of both tables at
    :func:`snapshot_epochs` (the games are the same with or without them).
    """
    rng_g, rng_i = simulation_streams(seed)
    rb = default_rule_base()
    games = config.games(game)
    guard = config.new_guard_tables(rb)
    both = config.learn == "both"
    invader = config.new_invader_tables(rb) if both else None
    kind = LEARNING_INVADER if both else FIXED_INVADERS[config.invader]
    frame = FRAMES[config.frame]
    test_i, test_g = Pose(*config.test_invader, 0.0), Pose(*config.test_guard, 0.0)
    greedy_g = config.guard_greedy()
    greedy_i = config.invader_greedy() if both else None
    payoffs = np.zeros(config.epochs)
    outcomes = np.zeros(config.epochs, dtype=np.int64)
    steps = 0
    final = None
    keep_at = set(snapshot_epochs(config.epochs, snapshots)) if both else set()
    kept: list[Snapshot] = []
    for j in range(config.epochs):
        if j in keep_at:
            kept.append(_snapshot(j, guard, invader))
        start_i, start_g = config.region.draw(rng_g)
        f_i = config.invader_factors(j) if both else None
        steps += games.play(
            kind, start_i, start_g, guard, config.guard_factors(j), rng_g,
            invader, f_i, rng_i, frame,
        )[1]  # fmt: skip
        keep = j == config.epochs - 1
        code, n, value, rec = games.play(
            kind, test_i, test_g, guard, greedy_g, rng_g, invader, greedy_i, rng_i, frame, keep
        )
        steps += n
        payoffs[j], outcomes[j] = value, code
        if keep:
            final = rec
    assert final is not None
    if config.epochs in keep_at:
        kept.append(_snapshot(config.epochs, guard, invader))
    return GuardSimulation(index, payoffs, outcomes, guard, invader, final, steps, kept)


def _snapshot(epoch: int, guard: tuple[np.ndarray, ...], invader: Any) -> Snapshot:
    return Snapshot(epoch, tuple(t.copy() for t in guard), tuple(t.copy() for t in invader))


def simulation_seeds(config: GuardTrainingConfig) -> list[np.random.SeedSequence]:
    """The seed sequence of each simulation: children of ``SeedSequence(config.seed)``."""
    return np.random.SeedSequence(config.seed).spawn(config.runs)


def run_guard_simulations(
    config: GuardTrainingConfig,
    workers: int = 1,
    game: GameConfig | None = None,
    snapshots: int = 0,
) -> list[GuardSimulation]:
    """Every simulation of ``config`` on ``workers`` threads (compiled loops release the GIL)."""
    from concurrent.futures import ThreadPoolExecutor

    seeds = simulation_seeds(config)
    with ThreadPoolExecutor(max_workers=max(1, workers)) as pool:
        futures = [
            pool.submit(run_guard_simulation, config, i, seeds[i], game, snapshots)
            for i in range(config.runs)
        ]
        return [f.result() for f in futures]


def fixed_payoff(
    invader: str,
    guard: str,
    invader_start: tuple[float, float] = DEFAULT_INVADER_START,
    guard_start: tuple[float, float] = DEFAULT_GUARD_START,
    game: GameConfig | None = None,
) -> float:
    """Payoff [units] of two fixed strategies from the given starts."""
    check_choice("guard", guard, GUARDS)
    return CompiledGames(game or GameConfig()).play(
        FIXED_INVADERS[invader], GUARDS[guard], Pose(*invader_start, 0.0), Pose(*guard_start, 0.0)
    )[2]


def guard_payoffs(
    config: GuardTrainingConfig,
    guard: tuple[np.ndarray, ...],
    invader: str,
    starts: Sequence[tuple[Pose, Pose]],
    rng: np.random.Generator,
    game: GameConfig | None = None,
) -> np.ndarray:
    """Payoffs [units] of the guard's tables played greedily against a fixed invader.

    The tables are copied, never changed; ``rng`` breaks FQL's ties.
    """
    games = config.games(game)
    copies = tuple(t.copy() for t in guard)
    kind = FIXED_INVADERS[invader]
    frame = FRAMES[config.frame]
    greedy = config.guard_greedy()
    return np.array(
        [games.play(kind, i, g, copies, greedy, rng, frame=frame)[2] for i, g in starts]
    )


def train_response(
    config: GuardTrainingConfig,
    frozen: tuple[np.ndarray, ...],
    side: str,
    seed: np.random.SeedSequence,
    game: GameConfig | None = None,
    region: TrainingRegion | None = None,
) -> tuple[np.ndarray, ...]:
    """The tables of a fresh learner of the other side trained against ``frozen``.

    ``side`` is the frozen side (``guard`` or ``invader``); the learner trains for
    ``config.epochs`` epochs (the co-learners' budget) from ``region`` (default:
    ``config.region``). The frozen tables are copied, never changed.
    """
    check_choice("side", side, ("guard", "invader"))
    rng_g, rng_i = simulation_streams(seed)
    rb = default_rule_base()
    games = config.games(game)
    frame = FRAMES[config.frame]
    region = region or config.region
    frozen = tuple(t.copy() for t in frozen)
    if side == "guard":
        guard, invader = frozen, config.new_invader_tables(rb)
    else:
        guard, invader = config.new_guard_tables(rb), frozen
    greedy_g, greedy_i = config.guard_greedy(), config.invader_greedy()
    for j in range(config.epochs):
        start_i, start_g = region.draw(rng_g)
        f_g = greedy_g if side == "guard" else config.guard_factors(j)
        f_i = config.invader_factors(j) if side == "guard" else greedy_i
        games.play(
            LEARNING_INVADER, start_i, start_g, guard, f_g, rng_g, invader, f_i, rng_i, frame
        )
    return invader if side == "guard" else guard
