"""The invader's two-player training: one simulation, its greedy games and its benchmarks.

One *simulation* starts from a zero Q-table. Epoch ``j`` is one training game from random
starts with the learning factors of eq. (13) at ``j``, then one greedy test game from the fixed
test starts (``alpha = gamma = epsilon = 0``). The test payoffs are the learning curve.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np

from learning.facl import ACFactors, ACInvader
from learning.fql import FQLInvader, StepFactors
from learning.fuzzy import RuleBase, default_rule_base
from learning.kernels.pair import CompiledACGames, CompiledGames
from learning.qtable import ACTable, QTable, Table
from learning.train.config import (
    ENGINES,
    REACH_TEST_INVADER,
    REACH_TEST_SEED,
    SimulationResult,
    TrainingConfig,
)
from sim.core.backend import Backend, KinematicBackend
from sim.core.config import DEFAULT_GUARD_START, DEFAULT_INVADER_START, GameConfig
from sim.core.game import game_streams, play_game
from sim.core.policies import GUARD_OPTIMAL, GUARDS, INVADER_FQL, INVADER_NE, Guard, Pose
from sim.core.record import GameRecord
from sim.core.rules import OUTCOME_NAMES, check_starts
from sim.registry import make_backend
from sim.util.validate import check_choice

_WORLD_STREAM = 1 << 20
"""Spawn index of a physics simulation's world stream (far from any index a training run uses)."""


def run_invader_simulation(
    config: TrainingConfig,
    index: int,
    seed: np.random.SeedSequence,
    game: GameConfig | None = None,
    engine: str = "compiled",
    on_epoch: Callable[[int], None] | None = None,
    epochs: int | None = None,
) -> SimulationResult:
    """Simulation ``index`` of a two-player training run (Algorithm 2) from its own seeds.

    ``engine="plain"`` plays every game through the per-step Python runner instead of the
    compiled loop: the same numbers, far slower (benchmark baseline and equivalence
    reference). ``engine="physics"`` plays on the physics robots (``config.physics``); their
    start jitter and tracker noise draw from a second stream spawned from ``seed``.
    ``epochs`` overrides ``config.epochs`` (to time a prefix). A two-player run only (a team
    run is :func:`learning.train.team.run_team_simulation`;
    :func:`learning.train.run.run_simulation` chooses).
    """
    game = game or GameConfig()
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


def physics_benchmarks(
    config: TrainingConfig, tables: list[QTable], game: GameConfig
) -> tuple[float, list[float]]:
    """NE benchmark and reach test on the physics robots (one game each, seeded)."""
    from sim.core.policies import FixedInvader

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
