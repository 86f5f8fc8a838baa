"""What a training run is: its settings, its result, and one simulation's result.

A :class:`TrainingConfig` defines a run (paper Algorithm 2: ``runs`` independent simulations of
``epochs`` train-test epochs); :class:`SimulationResult` is one simulation, :class:`TrainingResult`
the whole run with the benchmarks it is compared with. Every trainer (:mod:`.invader`,
:mod:`.team`) and the dispatch above them (:mod:`.run`) share these types.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field, replace
from typing import Any

import numpy as np

from learning.facl import ACFactors, ACSchedule, FACLConfig
from learning.fql import FQLConfig, LearningSchedule, StepFactors
from learning.fuzzy import RuleBase, default_rule_base
from learning.qtable import ACTable, QTable, Table
from sim.core.config import DEFAULT_GUARD_START, DEFAULT_INVADER_START, GameConfig
from sim.core.policies import GUARDS
from sim.core.record import GameRecord
from sim.core.rules import OUTCOME_NAMES
from sim.core.starts import TrainingRegion
from sim.physics import PhysicsParams
from sim.registry import BACKENDS
from sim.team.game import TeamRecord
from sim.team.rules import TEAM_GUARDS, parse_teams
from sim.util.limits import MAX_EPOCHS, MAX_RUNS, MAX_SEED
from sim.util.stats import sample_sd
from sim.util.validate import ConfigError, check_choice, check_int

REACH_TEST_INVADER: tuple[float, float] = (7.0, 7.0)
"""Invader start of the reach test (paper Fig. 11) [units]; the guard starts at (5, 25)."""
LEARNERS = ("fql", "facl")
"""The learners: the paper's fuzzy Q-learning, the fuzzy actor-critic (:mod:`learning.facl`)."""
ENGINES = ("compiled", "plain", "physics")
"""How a simulation plays: compiled kinematic loop, plain Python, physics robots."""
REACH_TEST_SEED = 0
"""Seed of the reach test's tie-breaking: the same as ``territory play``'s default."""


def check_budget(runs: int, epochs: int, seed: int) -> None:
    """A run's ``runs`` and ``epochs`` (from 1 to their caps) and its ``seed`` (0 to the cap)."""
    check_int("runs", runs, 1, MAX_RUNS)
    check_int("epochs", epochs, 1, MAX_EPOCHS)
    check_int("seed", seed, 0, MAX_SEED)


def learner_label(learner: str) -> str:
    """A learner's name in titles and summaries: ``FQL`` or ``actor-critic``."""
    return "FQL" if learner == "fql" else "actor-critic"


def learner_factors(
    learner: str, fql: FQLConfig, facl: FACLConfig, j: int | None
) -> StepFactors | ACFactors:
    """The factors of training epoch ``j`` of ``learner``'s settings; ``None``: a test game's."""
    chosen = fql if learner == "fql" else facl
    return chosen.greedy() if j is None else chosen.factors(j)


@dataclass
class SimulationResult:
    """One simulation: its learning curve, its final table and two recorded test games."""

    index: int
    test_payoffs: np.ndarray
    """Test payoff after each epoch [units]."""
    test_outcomes: np.ndarray
    """Outcome code of each test game (a team game: how many invaders reached)."""
    q: np.ndarray
    """Final table: FQL's Q-table, or the actor-critic's actor (a heading per rule [rad])."""
    first_test: GameRecord | TeamRecord
    """The test game of the first epoch (paper Fig. 8/12; a team run's is a team record)."""
    final_test: GameRecord | TeamRecord
    """The test game of the last epoch (paper Fig. 9/13)."""
    steps: int
    """Control steps played, training and test [-]."""
    critic: np.ndarray | None = None
    """The actor-critic's final critic (None for FQL)."""


@dataclass(frozen=True)
class TrainingConfig:
    """Everything that defines a training run; two runs with equal configs are equal."""

    guard: str = "optimal"
    """The guard the invader trains and is tested against."""
    runs: int = 10
    """Independent simulations [-]."""
    epochs: int = 400
    """Epochs per simulation: one training and one test game each [-]."""
    seed: int = 0
    """Root of the ``SeedSequence`` the simulations' streams are spawned from."""
    learner: str = "fql"
    """Which learner trains: ``fql`` (the paper's) or ``facl`` (the actor-critic)."""
    fql: FQLConfig = field(default_factory=FQLConfig)
    """The FQL learner's settings (used when ``learner="fql"``)."""
    facl: FACLConfig = field(default_factory=FACLConfig)
    """The actor-critic's settings (used when ``learner="facl"``)."""
    region: TrainingRegion = field(default_factory=TrainingRegion)
    """Training start region."""
    test_invader: tuple[float, float] = DEFAULT_INVADER_START
    """Test-game invader start [units]."""
    test_guard: tuple[float, float] = DEFAULT_GUARD_START
    """Test-game guard start [units]."""
    preset: str = "paper"
    """Name of the preset these settings came from (documentation only)."""
    backend: str = "kinematic"
    """Where the games are played: the ideal model, or the physics robots (headless)."""
    physics: PhysicsParams | None = None
    """The physics parameters for ``backend="physics"`` (None: the defaults)."""
    teams: str = "1v1"
    """``NvM``: ``N`` learning invaders sharing one table against ``M`` guards
    (docs/rules.md §6; kinematic model, guard teams ``optimal``, ``optimal-r``, ``irrational``)."""

    def __post_init__(self) -> None:
        check_choice("guard", self.guard, GUARDS)
        parse_teams(self.teams)
        if self.teams != "1v1":
            if self.backend != "kinematic":
                raise ConfigError(f"teams: {self.teams} trains on the kinematic model only")
            if self.guard not in TEAM_GUARDS:
                raise ConfigError(
                    f"guard: a team game takes one of {', '.join(TEAM_GUARDS)}, got {self.guard!r}"
                )
        check_choice("learner", self.learner, LEARNERS)
        check_choice("backend", self.backend, BACKENDS)
        if self.backend == "physics" and self.physics is None:
            object.__setattr__(self, "physics", PhysicsParams())
        if self.backend == "kinematic" and self.physics is not None:
            raise ConfigError("physics: only with backend='physics'")
        check_budget(self.runs, self.epochs, self.seed)

    @property
    def label(self) -> str:
        """The learner's name in titles and summaries: ``FQL`` or ``actor-critic``."""
        return learner_label(self.learner)

    def factors(self, j: int) -> StepFactors | ACFactors:
        """The learner's factors of training epoch ``j``."""
        return learner_factors(self.learner, self.fql, self.facl, j)

    def greedy(self) -> StepFactors | ACFactors:
        """The learner's factors of a test game (no learning, no exploring)."""
        return learner_factors(self.learner, self.fql, self.facl, None)

    def new_tables(self, rb: RuleBase) -> tuple[np.ndarray, ...]:
        """A simulation's starting tables: ``(q,)`` zero for FQL, ``(actor, critic)`` else."""
        if self.learner == "fql":
            return (np.zeros((rb.n_rules, rb.n_actions)),)
        return self.facl.new_tables(rb)

    def starting_table(self, meta: dict[str, Any] | None = None) -> Table:
        """The table a simulation starts from (:meth:`new_tables`): the learner's prior."""
        tables = self.new_tables(default_rule_base())
        return self._as_table(tables[0], tables[1] if len(tables) > 1 else None, meta)

    def table(self, sim: SimulationResult, meta: dict[str, Any] | None = None) -> Table:
        """The final table of ``sim`` as a file's :class:`QTable` or :class:`ACTable`."""
        return self._as_table(sim.q, sim.critic, meta)

    def _as_table(
        self, q: np.ndarray, critic: np.ndarray | None, meta: dict[str, Any] | None
    ) -> Table:
        if self.learner == "fql":
            return QTable(q, defuzz=self.fql.defuzz, meta=meta or {})
        assert critic is not None
        return ACTable(q, critic, self.facl, meta=meta or {})

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready form (also stored in every Q-table's metadata).

        ``teams`` appears only when it is not ``1v1``: a 1v1 run's files stay as they were.
        """
        data = asdict(self)
        if self.teams == "1v1":
            del data["teams"]
        return data

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> TrainingConfig:
        """Inverse of :meth:`to_dict`."""
        fql = dict(data["fql"])
        fql["schedule"] = LearningSchedule(**fql["schedule"])
        facl = dict(data.get("facl") or {"schedule": {}})
        facl["schedule"] = ACSchedule(**facl["schedule"])
        region = {k: tuple(v) if isinstance(v, list) else v for k, v in data["region"].items()}
        physics = data.get("physics")
        if physics is not None:
            physics = PhysicsParams.from_dict(physics)
        return cls(
            **{
                **data,
                "fql": FQLConfig(**fql),
                "facl": FACLConfig(**facl),
                "region": TrainingRegion(**region),
                "test_invader": tuple(data["test_invader"]),
                "test_guard": tuple(data["test_guard"]),
                "physics": physics,
            }
        )


@dataclass
class TrainingResult:
    """A whole training run: every simulation plus the benchmarks it is compared with."""

    config: TrainingConfig
    simulations: list[SimulationResult]
    ne_payoff: float
    """NE invader vs the same guard from the test starts [units]."""
    reach_payoffs: list[float]
    """Reach test (paper Fig. 11): each final table vs the optimal guard from (7, 7)."""
    wall_s: float
    """Wall time of the simulations [s]."""
    extra: dict[str, Any] = field(default_factory=dict)

    @property
    def curves(self) -> np.ndarray:
        """``(runs, epochs)`` test payoffs [units]."""
        return np.array([s.test_payoffs for s in self.simulations])

    @property
    def final_payoffs(self) -> np.ndarray:
        """Test payoff of the last epoch of each run [units]."""
        return self.curves[:, -1]

    @property
    def median_run(self) -> int:
        """Index of the run whose final payoff is the (lower) median.

        The representative table the sim-to-real tests use, as the paper used the one table
        of its Figs. 9 and 13.
        """
        order = np.argsort(self.final_payoffs, kind="stable")
        return int(order[(len(order) - 1) // 2])

    def median_table(self, meta: dict[str, Any] | None = None) -> Table:
        """A copy of the :attr:`median_run`'s final table, with the run's settings."""
        sim = self.simulations[self.median_run]
        critic = None if sim.critic is None else sim.critic.copy()
        return self.config.table(replace(sim, q=sim.q.copy(), critic=critic), meta)

    def summary(self) -> dict[str, Any]:
        """The headline numbers (``summary.json``); a team run's count who reached instead."""
        final = self.final_payoffs
        curves = self.curves
        tail = max(1, min(50, curves.shape[1] // 4))
        c = self.config
        out: dict[str, Any] = {"teams": c.teams} if c.teams != "1v1" else {}
        out.update(guard=c.guard, backend=c.backend, preset=c.preset, learner=c.learner)
        out.update(defuzz=c.fql.defuzz, runs=c.runs, epochs=c.epochs, seed=c.seed)
        out.update(
            mean=float(final.mean()), std=sample_sd(final), final_payoffs=[float(v) for v in final]
        )
        if c.teams != "1v1":
            reached = [int(s.test_outcomes[-1]) for s in self.simulations]
            out.update(final_reached=reached, reached_mean=float(np.mean(reached)))
        else:
            outcomes = [OUTCOME_NAMES[s.test_outcomes[-1]] for s in self.simulations]
            out.update(final_outcomes=outcomes, runs_reaching=sum(o == "reached" for o in outcomes))
        out.update(
            median_run=self.median_run,
            converged_mean=float(curves[:, -tail:].mean()),
            converged_epochs=tail,
            ne_payoff=float(self.ne_payoff),
            gap_to_ne=float(final.mean() - self.ne_payoff),
        )
        if c.teams == "1v1":
            reach = np.array(self.reach_payoffs)
            out["reach_test"] = {
                "invader_start": list(REACH_TEST_INVADER),
                "guard": "optimal",
                "backend": c.backend,
                "payoffs": [float(v) for v in reach],
                "reached": int(np.sum(reach <= GameConfig().territory_radius)),
                "of": len(self.reach_payoffs),
            }
        out.update(
            control_steps=int(sum(s.steps for s in self.simulations)), wall_s=float(self.wall_s)
        )
        return {**out, **self.extra}
