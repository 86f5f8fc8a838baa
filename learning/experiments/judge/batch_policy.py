"""A policy of the batched game judged as the league judges tables: every start, every opponent.

A network trained through :func:`sim.make_batch` (BenchMARL's MAPPO through
:mod:`sim.envs.benchmarl`, for instance) acts on the batch's observations, so it is played in
the batch: :func:`batch_payoffs` starts one game per start of a start set
(:meth:`sim.envs.vector.Batch.place`) and steps them all with the policy's greedy actions
until every game has ended. :func:`league_with` adds the policy as one more entrant of a league
of the analytic strategies on the same starts, so that :func:`learning.experiments.judge.league.
regret` gives its regret to the best analytic response per start, beside the analytic team
(the pairwise-NE invaders, the assignment guards) from the same starts.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np

from learning.experiments.judge.league import (
    ANALYTIC_GUARDS,
    ANALYTIC_INVADERS,
    Entrant,
    League,
    Start,
    analytic,
    play_league,
)
from sim.core.config import GameConfig
from sim.core.rules import OUTCOME_NAMES
from sim.envs.vector import Batch
from sim.util.validate import ConfigError, check_choice

Act = Callable[[np.ndarray], np.ndarray]
"""A greedy policy: observations ``[B, A, D]`` to actions ``[B, A]`` (or ``[B, A, 1]``)."""


def batch_payoffs(
    act: Act,
    side: str,
    opponent: str,
    starts: Sequence[Start],
    hold: int = 1,
    action: str = "continuous",
    game: GameConfig | None = None,
) -> tuple[np.ndarray, list[str]]:
    """The team payoff [units] and outcomes of ``act``'s games from every start.

    ``side``: who ``act`` plays (``invader`` or ``guard``, every player of that team);
    ``opponent``: the analytic strategy of the other team. Each decision is held ``hold``
    control periods, as in training.
    """
    check_choice("side", side, ("invader", "guard"))
    if not starts:
        raise ConfigError("starts: the start set is empty")
    teams = f"{len(starts[0].invaders)}v{len(starts[0].guards)}"
    fixed = {"guard": opponent} if side == "invader" else {"invader": opponent}
    batch = Batch(len(starts), teams=teams, learn=side, hold=hold, action=action,
                  config=game, seed=0, **fixed)  # fmt: skip
    try:
        batch.place(range(len(starts)), [s.invaders for s in starts], [s.guards for s in starts])
        obs = batch.observations()
        while not batch.over.all():
            obs = batch.advance(act(obs))[0]
        outcomes = [";".join(OUTCOME_NAMES[c] for c in row) for row in batch.status]
        return batch.team_payoffs(), outcomes
    finally:
        batch.close()


def league_with(
    label: str,
    side: str,
    act: Act,
    starts: Sequence[Start],
    start_set_name: str,
    hold: int = 1,
    action: str = "continuous",
    game: GameConfig | None = None,
) -> League:
    """The league of every analytic strategy on ``starts``, with ``act`` as entrant ``label``."""
    base = play_league(analytic("invader"), analytic("guard"), starts, start_set_name, game=game)
    opponents = ANALYTIC_GUARDS if side == "invader" else ANALYTIC_INVADERS
    played = [batch_payoffs(act, side, o, starts, hold, action, game) for o in opponents]
    pays = np.stack([p for p, _ in played])  # [opponent, start]
    outs = np.array([o for _, o in played], dtype=object)
    entrant = Entrant(label, side)
    if side == "invader":
        invaders, guards = [*base.invaders, entrant], base.guards
        payoffs = np.concatenate([base.payoffs, pays[None]], axis=0)
        outcomes = np.concatenate([base.outcomes, outs[None]], axis=0)
    else:
        invaders, guards = base.invaders, [*base.guards, entrant]
        payoffs = np.concatenate([base.payoffs, pays[:, None]], axis=1)
        outcomes = np.concatenate([base.outcomes, outs[:, None]], axis=1)
    return League(
        invaders, guards, list(starts), start_set_name, payoffs, outcomes, base.seeds,
        base.backend, base.teams,
    )  # fmt: skip
