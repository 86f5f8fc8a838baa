"""Training a team of learning invaders that share one table (docs/rules.md §6).

A team simulation is :func:`learning.train.run.run_simulation`'s train-test loop on the team
game: epoch ``j`` is one training game from starts drawn in the paper's two regions
(:meth:`sim.core.starts.TrainingRegion.draw_team`) with the learning factors of epoch ``j``, then
one greedy test game from the team's default starts (docs/rules.md §6). Its test payoff is
the team payoff and its outcome the count of invaders that reached the territory. All games
run in the compiled team loop (:mod:`learning.kernels.team`) on the kinematic model.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from learning.fuzzy import default_rule_base
from learning.kernels.team import CompiledTeamLearning
from learning.qtable import ACTable, Table
from learning.train.config import SimulationResult, TrainingConfig
from sim.core.config import GameConfig
from sim.core.game import game_streams
from sim.core.rules import OUTCOME_NAMES
from sim.team.game import CompiledTeamGames, TeamRecord
from sim.team.rules import TEAM_GUARDS, TeamConfig, parse_teams
from sim.util.validate import check_choice

EVALUATION_GUARDS = ("optimal", "irrational")
"""The guard teams a trained team table is evaluated against."""


def team_test_starts(teams: str, game: GameConfig | None = None) -> tuple[np.ndarray, np.ndarray]:
    """The test starts of an ``NvM`` game: the team's default starts [units, rad]."""
    return TeamConfig(teams, game=game or GameConfig()).start_arrays()


def run_team_simulation(
    config: TrainingConfig,
    index: int,
    seed: np.random.SeedSequence,
    game: GameConfig | None = None,
    on_epoch: Callable[[int], None] | None = None,
    epochs: int | None = None,
    as_pair: bool = False,
) -> SimulationResult:
    """Simulation ``index`` of a team training run, from its own seed sequence.

    ``as_pair`` (``1v1`` only) stores the test games as two-player records with outcome
    codes, the form :func:`learning.train.run.run_simulation` gives: a 1v1 team simulation
    then equals the 1v1 learner's to the bit (a test compares them).
    """
    game = game or GameConfig()
    n, m = parse_teams(config.teams)
    rng = np.random.Generator(np.random.PCG64(seed))
    rb = default_rule_base()
    tables = config.new_tables(rb)
    games = CompiledTeamLearning(rb, config.facl.heading_sets, game)
    guard = TEAM_GUARDS[check_choice("guard", config.guard, TEAM_GUARDS)]
    test_inv, test_grd = team_test_starts(config.teams, game)
    greedy = config.greedy()
    n_epochs = config.epochs if epochs is None else epochs
    payoffs = np.zeros(n_epochs)
    outcomes = np.zeros(n_epochs, dtype=np.int64)
    steps = 0
    first = final = None
    for j in range(n_epochs):
        train_i, train_g = config.region.draw_team(rng, n, m, game.capture_distance)
        steps += games.play(guard, train_i, train_g, tables, config.factors(j), rng).steps
        keep = j in (0, n_epochs - 1)
        rec = games.play(guard, test_inv, test_grd, tables, greedy, rng, record=keep)
        steps += rec.steps
        payoffs[j] = rec.team_payoff
        outcomes[j] = OUTCOME_NAMES.index(rec.outcomes[0]) if as_pair else rec.reached
        kept = rec.game_record() if as_pair and keep else rec
        if j == 0:
            first = kept
        if j == n_epochs - 1:
            final = kept
        if on_epoch is not None:
            on_epoch(index)
    critic = tables[1] if len(tables) > 1 else None
    return SimulationResult(index, payoffs, outcomes, tables[0], first, final, steps, critic)


def table_arrays(table: Table) -> tuple[tuple[np.ndarray, ...], object, int]:
    """Copies of a table's arrays, its greedy factors and its critic's heading sets."""
    if isinstance(table, ACTable):
        tables = (table.actor.copy(), table.critic.copy())
        return tables, table.facl.greedy(), table.facl.heading_sets
    return (table.q.copy(),), table.greedy_factors(), 1


def greedy_team_games(
    table: Table,
    teams: str,
    guard: str,
    games: int = 1,
    seed: int | np.random.SeedSequence = 0,
    game: GameConfig | None = None,
    starts: tuple[np.ndarray, np.ndarray] | None = None,
    record: bool = False,
) -> list[TeamRecord]:
    """``games`` greedy team games of ``table`` shared by every invader against ``guard``.

    From ``starts`` (the team's default starts when ``None``); game ``k`` breaks FQL's ties
    with the invader stream of child ``k`` of ``seed`` (:func:`sim.core.game.game_streams`, as
    ``territory evaluate``'s games). The table is never changed.
    """
    game = game or GameConfig()
    guard_kind = TEAM_GUARDS[check_choice("guard", guard, TEAM_GUARDS)]
    inv, grd = starts if starts is not None else team_test_starts(teams, game)
    arrays, greedy, heading_sets = table_arrays(table)
    player = CompiledTeamLearning(table.rule_base, heading_sets, game)
    root = seed if isinstance(seed, np.random.SeedSequence) else np.random.SeedSequence(seed)
    records = []
    for k in range(games):
        invader_rng, _ = game_streams(root, k)
        records.append(player.play(guard_kind, inv, grd, arrays, greedy, invader_rng, record))
    return records


def team_benchmark(teams: str, guard: str, game: GameConfig | None = None) -> TeamRecord:
    """The pairwise-NE invader team against ``guard`` from the team's default starts."""
    game = game or GameConfig()
    return CompiledTeamGames(game).play(TeamConfig(teams, game=game), "ne", guard)


def evaluate_team_tables(
    tables: list[Table], teams: str, game: GameConfig | None = None
) -> dict[str, dict]:
    """Each table greedy from the team's test starts against every evaluation guard team.

    ``{guard: {"payoffs": [...], "reached": [...], "mean": ..., "ne_payoff": ...,
    "ne_reached": ...}}``, one game per table (seed 0 breaks FQL's ties), beside the
    pairwise-NE team's game from the same starts.
    """
    out = {}
    for guard in EVALUATION_GUARDS:
        recs = [greedy_team_games(t, teams, guard, 1, 0, game)[0] for t in tables]
        ne = team_benchmark(teams, guard, game)
        payoffs = [r.team_payoff for r in recs]
        out[guard] = {
            "payoffs": payoffs,
            "reached": [r.reached for r in recs],
            "mean": float(np.mean(payoffs)),
            "ne_payoff": ne.team_payoff,
            "ne_reached": ne.reached,
        }
    return out
