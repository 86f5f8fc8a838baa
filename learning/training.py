"""Training (paper Algorithm 2, train-test): N independent simulations of E epochs each.

One *simulation* starts from a zero Q-table. Epoch ``j`` is one training game from random
starts with the learning factors of eq. (13) at ``j``, then one greedy test game from the fixed
test starts (``alpha = gamma = epsilon = 0``). The test payoffs are the learning curve.
Simulations get independent random streams spawned from one ``numpy.random.SeedSequence`` and
run on threads (the compiled loop releases the GIL), so the results do not depend on the
number of workers.
"""

from __future__ import annotations

import multiprocessing
import os
import threading
import time
from collections.abc import Callable, Sequence
from concurrent.futures import ThreadPoolExecutor, wait
from dataclasses import asdict, dataclass, field, replace
from typing import Any

import numpy as np

from learning.facl import ACFactors, ACInvader, ACSchedule, FACLConfig
from learning.fql import FQLConfig, FQLInvader, LearningSchedule, StepFactors
from learning.fuzzy import RuleBase, default_rule_base
from learning.kernel import CompiledACGames, CompiledGames
from learning.pool import run_tasks
from learning.qtable import ACTable, QTable, Table
from learning.simulation import SimulationResult
from sim.backend import Backend, KinematicBackend
from sim.backends import BACKENDS, make_backend
from sim.config import DEFAULT_GUARD_START, DEFAULT_INVADER_START, GameConfig
from sim.game import game_streams, play_game
from sim.limits import MAX_EPOCHS, MAX_RUNS, MAX_SEED
from sim.physics import PhysicsParams
from sim.policies import GUARD_OPTIMAL, GUARDS, INVADER_FQL, INVADER_NE, Guard, Pose
from sim.record import GameRecord
from sim.rules import OUTCOME_NAMES, check_starts
from sim.starts import TrainingRegion
from sim.stats import sample_sd
from sim.team import TEAM_GUARDS, parse_teams
from sim.validate import ConfigError, check_choice, check_int

REACH_TEST_INVADER: tuple[float, float] = (7.0, 7.0)
"""Invader start of the reach test (paper Fig. 11) [units]; the guard starts at (5, 25)."""
LEARNERS = ("fql", "facl")
"""The learners: the paper's fuzzy Q-learning, the fuzzy actor-critic (:mod:`learning.facl`)."""
ENGINES = ("compiled", "plain", "physics")
"""How :func:`run_simulation` plays: compiled kinematic loop, plain Python, physics robots."""
_WORLD_STREAM = 1 << 20
"""Spawn index of a physics simulation's world stream (far from any index a training run uses)."""
REACH_TEST_SEED = 0
"""Seed of the reach test's tie-breaking: the same as ``territory play``'s default."""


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
        for name in ("runs", "epochs"):
            check_int(name, getattr(self, name), 1, MAX_RUNS if name == "runs" else MAX_EPOCHS)
        check_int("seed", self.seed, 0, MAX_SEED)

    @property
    def label(self) -> str:
        """The learner's name in titles and summaries: ``FQL`` or ``actor-critic``."""
        return "FQL" if self.learner == "fql" else "actor-critic"

    def factors(self, j: int) -> StepFactors | ACFactors:
        """The learner's factors of training epoch ``j``."""
        return self.fql.factors(j) if self.learner == "fql" else self.facl.factors(j)

    def greedy(self) -> StepFactors | ACFactors:
        """The learner's factors of a test game (no learning, no exploring)."""
        return self.fql.greedy() if self.learner == "fql" else self.facl.greedy()

    def new_tables(self, rb: RuleBase) -> tuple[np.ndarray, ...]:
        """A simulation's starting tables: ``(q,)`` zero for FQL, ``(actor, critic)`` else."""
        if self.learner == "fql":
            return (np.zeros((rb.n_rules, rb.n_actions)),)
        return self.facl.new_tables(rb)

    def table(self, sim: SimulationResult, meta: dict[str, Any] | None = None) -> Table:
        """The final table of ``sim`` as a file's :class:`QTable` or :class:`ACTable`."""
        if self.learner == "fql":
            return QTable(sim.q, defuzz=self.fql.defuzz, meta=meta or {})
        assert sim.critic is not None
        return ACTable(sim.q, sim.critic, self.facl, meta=meta or {})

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
        """The headline numbers (``summary.json``)."""
        if self.config.teams != "1v1":
            return self._team_summary()
        final = self.final_payoffs
        curves = self.curves
        tail = max(1, min(50, curves.shape[1] // 4))
        reach = np.array(self.reach_payoffs)
        final_outcomes = [OUTCOME_NAMES[s.test_outcomes[-1]] for s in self.simulations]
        steps = sum(s.steps for s in self.simulations)
        return {
            "guard": self.config.guard,
            "backend": self.config.backend,
            "preset": self.config.preset,
            "learner": self.config.learner,
            "defuzz": self.config.fql.defuzz,
            "runs": self.config.runs,
            "epochs": self.config.epochs,
            "seed": self.config.seed,
            "mean": float(final.mean()),
            "std": sample_sd(final),
            "final_payoffs": [float(v) for v in final],
            "final_outcomes": final_outcomes,
            "median_run": self.median_run,
            "runs_reaching": int(sum(o == "reached" for o in final_outcomes)),
            "converged_mean": float(curves[:, -tail:].mean()),
            "converged_epochs": tail,
            "ne_payoff": float(self.ne_payoff),
            "gap_to_ne": float(final.mean() - self.ne_payoff),
            "reach_test": {
                "invader_start": list(REACH_TEST_INVADER),
                "guard": "optimal",
                "backend": self.config.backend,
                "payoffs": [float(v) for v in reach],
                "reached": int(np.sum(reach <= GameConfig().territory_radius)),
                "of": len(self.reach_payoffs),
            },
            "control_steps": int(steps),
            "wall_s": float(self.wall_s),
            **self.extra,
        }

    def _team_summary(self) -> dict[str, Any]:
        """A team run's headline numbers: team payoffs, and how many reached, per run."""
        final = self.final_payoffs
        curves = self.curves
        tail = max(1, min(50, curves.shape[1] // 4))
        reached = [int(s.test_outcomes[-1]) for s in self.simulations]
        return {
            "teams": self.config.teams,
            "guard": self.config.guard,
            "backend": self.config.backend,
            "preset": self.config.preset,
            "learner": self.config.learner,
            "defuzz": self.config.fql.defuzz,
            "runs": self.config.runs,
            "epochs": self.config.epochs,
            "seed": self.config.seed,
            "mean": float(final.mean()),
            "std": sample_sd(final),
            "final_payoffs": [float(v) for v in final],
            "final_reached": reached,
            "reached_mean": float(np.mean(reached)),
            "median_run": self.median_run,
            "converged_mean": float(curves[:, -tail:].mean()),
            "converged_epochs": tail,
            "ne_payoff": float(self.ne_payoff),
            "gap_to_ne": float(final.mean() - self.ne_payoff),
            "control_steps": int(sum(s.steps for s in self.simulations)),
            "wall_s": float(self.wall_s),
            **self.extra,
        }


def run_simulation(
    config: TrainingConfig,
    index: int,
    seed: np.random.SeedSequence,
    game: GameConfig | None = None,
    engine: str = "compiled",
    on_epoch: Callable[[int], None] | None = None,
    epochs: int | None = None,
) -> SimulationResult:
    """Run simulation ``index`` of the training run (Algorithm 2) from its own seed sequence.

    ``engine="plain"`` plays every game through the per-step Python runner instead of the
    compiled loop: the same numbers, far slower (benchmark baseline and equivalence
    reference). ``engine="physics"`` plays on the physics robots (``config.physics``); their
    start jitter and tracker noise draw from a second stream spawned from ``seed``.
    ``epochs`` overrides ``config.epochs`` (to time a prefix). A team run (``config.teams``
    not ``1v1``) plays :func:`learning.team_training.run_team_simulation`.
    """
    game = game or GameConfig()
    if config.teams != "1v1":
        from learning.team_training import run_team_simulation

        return run_team_simulation(config, index, seed, game, on_epoch, epochs)
    rng = np.random.Generator(np.random.PCG64(seed))
    rb = default_rule_base()
    tables = config.new_tables(rb)
    n_epochs = config.epochs if epochs is None else epochs
    world = None
    if engine == "physics":
        from sim.physics.engines import robots_backend

        # The child ``_WORLD_STREAM`` of ``seed``, built directly: ``seed.spawn`` would change
        # the caller's sequence, and a second run from it would get another world.
        world_seed = np.random.SeedSequence(
            seed.entropy, spawn_key=(*seed.spawn_key, _WORLD_STREAM)
        )
        world = robots_backend(game, config.physics, rng=np.random.default_rng(world_seed))
    play = _Player(engine, game, rb, config, world)
    test_i = Pose(*config.test_invader, 0.0)
    test_g = Pose(*config.test_guard, 0.0)
    greedy = config.greedy()
    payoffs = np.zeros(n_epochs)
    outcomes = np.zeros(n_epochs, dtype=np.int64)
    steps = 0
    first = final = None
    for j in range(n_epochs):
        train_i, train_g = config.region.draw(rng)
        steps += play(train_i, train_g, tables, config.factors(j), rng, record=False)[1]
        keep = j in (0, n_epochs - 1)
        code, n, value, rec = play(test_i, test_g, tables, greedy, rng, record=keep)
        steps += n
        payoffs[j], outcomes[j] = value, code
        if j == 0:
            first = rec
        if j == n_epochs - 1:
            final = rec
        if on_epoch is not None:
            on_epoch(index)
    if world is not None:
        world.close()
    critic = tables[1] if len(tables) > 1 else None
    return SimulationResult(index, payoffs, outcomes, tables[0], first, final, steps, critic)


class _Player:
    """Plays one learner's game on the chosen engine; ``(code, steps, payoff, record or None)``."""

    def __init__(
        self,
        engine: str,
        game: GameConfig,
        rb: RuleBase,
        config: TrainingConfig,
        world: Backend | None = None,
    ) -> None:
        check_choice("engine", engine, ENGINES)
        self._game = game
        self._rb = rb
        self._guard = config.guard
        self._fql = config.learner == "fql"
        self._games = None
        self._ac_games = None
        if engine == "compiled" and self._fql:
            self._games = CompiledGames(game, rb)
        elif engine == "compiled":
            self._ac_games = CompiledACGames(config.facl.heading_sets, game, rb)
        # The plain engine is all Python (the baseline); the physics one compiles the steps.
        self._compiled_steps = engine == "physics"
        self._world = world if world is not None else KinematicBackend(game)

    def __call__(
        self,
        invader: Pose,
        guard: Pose,
        tables: tuple[np.ndarray, ...],
        factors: StepFactors | ACFactors,
        rng: np.random.Generator,
        record: bool,
    ) -> tuple[int, int, float, GameRecord | None]:
        if self._ac_games is not None:
            actor, critic = tables
            g = GUARDS[self._guard]
            return self._ac_games.play(g, invader, guard, actor, critic, factors, rng, record)
        if self._games is not None:
            q = tables[0]
            g = GUARDS[self._guard]
            if record:
                rec = self._games.record(INVADER_FQL, g, invader, guard, q, factors, rng)
                return OUTCOME_NAMES.index(rec.outcome), rec.steps, rec.payoff, rec
            code, steps, value = self._games.play(INVADER_FQL, g, invader, guard, q, factors, rng)
            return code, steps, value, None
        fast = self._compiled_steps
        if self._fql:
            learner = FQLInvader(tables[0], self._rb, factors, self._game, rng, compiled=fast)
        else:
            learner = ACInvader(*tables, self._rb, factors, self._game, rng, compiled=fast)
        rec = play_game(
            self._world,
            learner,
            Guard(self._game, self._guard, compiled=fast),
            invader,
            guard,
        )
        return OUTCOME_NAMES.index(rec.outcome), rec.steps, rec.payoff, rec if record else None


def greedy_payoffs(
    config: TrainingConfig,
    tables: tuple[np.ndarray, ...],
    starts: Sequence[tuple[Pose, Pose]],
    rng: np.random.Generator,
    game: GameConfig | None = None,
) -> np.ndarray:
    """Payoffs [units] of ``tables`` played greedily from each ``(invader, guard)`` start pair.

    ``tables`` as :meth:`TrainingConfig.new_tables` makes them (FQL ``(q,)``, the
    actor-critic ``(actor, critic)``; copied, never changed), played against
    ``config.guard`` with :meth:`TrainingConfig.greedy` (no learning, no exploring) by the
    compiled loop; ``rng`` breaks FQL's ties between equal Q-values.
    """
    game = game or GameConfig()
    play = _Player("compiled", game, default_rule_base(), config)
    greedy = config.greedy()
    copies = tuple(t.copy() for t in tables)
    return np.array([play(i, g, copies, greedy, rng, record=False)[2] for i, g in starts])


def simulation_seeds(config: TrainingConfig) -> list[np.random.SeedSequence]:
    """The seed sequence of each simulation: children of ``SeedSequence(config.seed)``."""
    return np.random.SeedSequence(config.seed).spawn(config.runs)


def run_training(
    config: TrainingConfig,
    workers: int | None = None,
    progress: Callable[[int, int], None] | None = None,
    game: GameConfig | None = None,
) -> TrainingResult:
    """Run all simulations of a training run here, on ``workers`` threads or processes.

    ``progress(done_epochs, total_epochs)`` is called from the calling thread about ten
    times a second while the training runs. See :func:`run_simulations`.
    """
    start = time.perf_counter()
    sims = run_simulations(config, range(config.runs), workers, progress, game)
    return finish_training(config, list(sims.values()), time.perf_counter() - start, game)


def run_simulations(
    config: TrainingConfig,
    indices: Sequence[int],
    workers: int | None = None,
    progress: Callable[[int, int], None] | None = None,
    game: GameConfig | None = None,
    on_result: Callable[[SimulationResult], None] | None = None,
) -> dict[int, SimulationResult]:
    """Run the simulations numbered ``indices`` on this machine; ``{index: result}``.

    Kinematic simulations run on threads (the compiled loop releases the GIL); physics ones
    in processes (PyBullet holds it), through :func:`learning.pool.run_tasks`. A
    simulation's result depends only on its index and the config, so any subset, in any
    order, on any number of workers gives the same results. ``on_result`` is called here as
    each finishes (to store it at once); ``progress`` counts epochs over ``indices``.
    """
    game = game or GameConfig()
    workers = workers or os.cpu_count() or 1
    seeds = simulation_seeds(config)
    indices = list(indices)
    total = len(indices) * config.epochs
    if not indices:
        return {}
    if config.backend == "physics":
        sims = _physics_simulations(config, indices, game, workers, progress, on_result)
    else:
        sims = _threaded_simulations(config, indices, seeds, game, workers, progress, on_result)
    if progress is not None:
        progress(total, total)
    return dict(sorted(sims.items()))


def finish_training(
    config: TrainingConfig,
    sims: Sequence[SimulationResult],
    wall_s: float,
    game: GameConfig | None = None,
) -> TrainingResult:
    """The training run of ``sims`` (every run, any order) with its benchmarks played."""
    game = game or GameConfig()
    sims = sorted(sims, key=lambda s: s.index)
    if [s.index for s in sims] != list(range(config.runs)):
        raise ConfigError(f"runs: {config.runs} simulations are needed, got {len(sims)}")
    tables = [config.table(s) for s in sims]
    if config.teams != "1v1":
        from learning.team_training import evaluate_team_tables, team_benchmark

        ne_team = team_benchmark(config.teams, config.guard, game)
        evaluation = evaluate_team_tables(tables, config.teams, game)
        result = TrainingResult(config, list(sims), ne_team.team_payoff, [], wall_s)
        result.extra.update(ne_reached=ne_team.reached, evaluation=evaluation)
        return result
    if config.backend == "physics":
        ne, reach = _physics_benchmarks(config, tables, game)
    else:
        ne = ne_benchmark(config.guard, config.test_invader, config.test_guard, game)
        reach = [reach_test(t, game) for t in tables]
    return TrainingResult(
        config=config, simulations=list(sims), ne_payoff=ne, reach_payoffs=reach, wall_s=wall_s
    )


def _threaded_simulations(config, indices, seeds, game, workers, progress, on_result):
    done = dict.fromkeys(indices, 0)
    lock = threading.Lock()
    total = len(indices) * config.epochs

    def on_epoch(index: int) -> None:
        with lock:
            done[index] += 1

    sims = {}
    with ThreadPoolExecutor(max_workers=workers) as pool:
        pending = {
            pool.submit(run_simulation, config, i, seeds[i], game, "compiled", on_epoch)
            for i in indices
        }
        while pending:
            if progress is not None:
                progress(sum(done.values()), total)
            finished, pending = wait(pending, timeout=0.1)
            for future in finished:
                sim = future.result()
                sims[sim.index] = sim
                if on_result is not None:
                    on_result(sim)
    return sims


_EPOCHS_DONE = None  # a worker process's view of the shared progress counters


def _init_worker(counters) -> None:
    global _EPOCHS_DONE
    _EPOCHS_DONE = counters


def _count_epoch(index: int) -> None:
    if _EPOCHS_DONE is not None:
        _EPOCHS_DONE[index] += 1


def simulate_physics(unit: tuple[TrainingConfig, int, GameConfig]) -> SimulationResult:
    """Simulation ``unit = (config, index, game)`` on the physics robots (a worker's task)."""
    config, index, game = unit
    seed = simulation_seeds(config)[index]
    return run_simulation(config, index, seed, game, "physics", _count_epoch)


def _physics_simulations(config, indices, game, workers, progress, on_result):
    # PyBullet holds the GIL while it steps, so the simulations run in processes; their
    # epochs are counted in shared memory, reported here by a thread while the parent waits.
    counters = multiprocessing.get_context("spawn").Array("i", config.runs, lock=False)
    total = len(indices) * config.epochs
    stop = threading.Event()

    def report() -> None:
        while progress is not None and not stop.wait(0.2):
            progress(sum(counters[i] for i in indices), total)

    sims = {}
    units = [(config, i, game) for i in indices]
    threading.Thread(target=report, daemon=True).start()
    try:
        for _, sim in run_tasks(
            simulate_physics, units, workers, initializer=_init_worker, initargs=(counters,)
        ):
            sims[sim.index] = sim
            if on_result is not None:
                on_result(sim)
    finally:
        stop.set()
    return sims


def _physics_benchmarks(
    config: TrainingConfig, tables: list[QTable], game: GameConfig
) -> tuple[float, list[float]]:
    """NE benchmark and reach test on the physics robots (one game each, seeded)."""
    from sim.policies import FixedInvader

    world = make_backend(
        "physics", game, rng=np.random.default_rng(REACH_TEST_SEED), params=config.physics
    )
    try:
        ne = play_game(
            world,
            FixedInvader(game, "ne"),
            Guard(game, config.guard),
            Pose(*config.test_invader, 0.0),
            Pose(*config.test_guard, 0.0),
        ).payoff
    finally:
        world.close()
    # The reach test: each table greedy, from REACH_TEST_INVADER, in game 0 of the streams
    # of REACH_TEST_SEED (the game `territory evaluate --games 1` plays from that seed).
    invader_start, guard_start = check_starts(game, REACH_TEST_INVADER, DEFAULT_GUARD_START)
    reach = []
    for table in tables:
        invader_rng, world_rng = game_streams(np.random.SeedSequence(REACH_TEST_SEED), 0)
        world = make_backend("physics", game, rng=world_rng, params=config.physics)
        try:
            invader = table.greedy_invader(game, invader_rng)
            guard = Guard(game, "optimal")
            reach.append(float(play_game(world, invader, guard, invader_start, guard_start).payoff))
        finally:
            world.close()
    return ne, reach


def ne_benchmark(
    guard: str,
    invader_start: tuple[float, float] = DEFAULT_INVADER_START,
    guard_start: tuple[float, float] = DEFAULT_GUARD_START,
    game: GameConfig | None = None,
) -> float:
    """Payoff of the NE invader against ``guard`` from the given starts [units]."""
    games = CompiledGames(game or GameConfig())
    return games.play(
        INVADER_NE, GUARDS[guard], Pose(*invader_start, 0.0), Pose(*guard_start, 0.0)
    )[2]


def reach_test(table: Table, game: GameConfig | None = None) -> float:
    """Greedy play of ``table`` from (7, 7) vs the optimal guard at (5, 25) (paper Fig. 11).

    Exactly what ``territory play --invader fql --qtable F --invader-start 7,7`` plays.
    Returns the payoff [units]; <= 2 means the territory was reached.
    """
    game = game or GameConfig()
    if isinstance(table, ACTable):
        return CompiledACGames(table.facl.heading_sets, game, table.rule_base).play(
            GUARD_OPTIMAL,
            Pose(*REACH_TEST_INVADER, 0.0),
            Pose(*DEFAULT_GUARD_START, 0.0),
            table.actor.copy(),
            table.critic.copy(),
            table.facl.greedy(),
            np.random.default_rng(REACH_TEST_SEED),
        )[2]
    games = CompiledGames(game, table.rule_base)
    return games.play(
        INVADER_FQL,
        GUARD_OPTIMAL,
        Pose(*REACH_TEST_INVADER, 0.0),
        Pose(*DEFAULT_GUARD_START, 0.0),
        table.q.copy(),
        table.greedy_factors(),
        np.random.default_rng(REACH_TEST_SEED),
    )[2]
