"""Many team games stepped together: the compiled core of the batched game.

``B`` independent ``N``v``M`` games on the kinematic model (``1v1`` included) live in stacked
pose arrays (``inv``: ``float64[B, N, 3]``, ``grd``: ``float64[B, M, 3]``) with each game's
outcome codes, finishing steps and step count. :func:`batch_step` advances the games
``lo .. hi - 1`` by one decision: the learning players' desired headings [rad] are held for
``hold`` control periods (fewer when the game ends first), the fixed side chooses anew every
period, and each player's reward is summed over the periods it played. :func:`observe_game`
writes every learning player's observation. Both compose the very rules of
:mod:`sim.team.rules` in the order of :class:`sim.team.match.TeamMatch`, so game ``b`` of a
batch gives the bits of one :class:`sim.team.match.TeamMatch` driven by the same headings.

Rewards are those of the multi-agent env: invader ``i``'s is eq. (12) against the guard it
was observing at the start of the period (its most constraining guard); every guard's is minus
the mean of the rewards of the invaders that played the period. Games ``lo .. hi - 1`` of one
call touch only their own rows, so disjoint ranges may run on several threads at once, each
with its own workspace (:func:`new_batch_workspace`).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from sim.core.config import kernel_params_from
from sim.core.geometry import wrap_angle
from sim.core.inputs import D_LIMIT, HEADINGS, position_reward, state_inputs
from sim.core.policies import GUARD_IRRATIONAL, GUARD_OPTIMAL_R, INVADER_NE_R, INVADER_STRAIGHT
from sim.core.rules import CAPTURED, REACHED, RUNNING, TIMEOUT, payoff
from sim.team.assignment import AssignmentWorkspace
from sim.team.rules import (
    MAX_PLAYERS,
    TeamWorkspace,
    constraining_guard,
    guard_headings,
    invader_headings,
    move_team,
    nearest_invader,
    new_team_workspace,
    pair_tables,
    update_outcomes,
)
from sim.util import jit
from sim.util.jit import register_jitable

DISCRETE, UNIT, HEADING = 0, 1, 2
"""Action kinds of :func:`learner_headings`: a heading index, ``a`` for ``pi a``, [rad]."""
_HEADINGS = np.array(HEADINGS)


class BatchGames(NamedTuple):
    """The state of ``B`` games of ``N`` invaders and ``M`` guards, in stacked arrays."""

    inv: np.ndarray
    """``float64[B, N, 3]``: the invaders' poses (x, y [units], phi [rad])."""
    grd: np.ndarray
    """``float64[B, M, 3]``: the guards' poses."""
    status: np.ndarray
    """``int64[B, N]``: each invader's outcome code, ``RUNNING`` while it plays."""
    finished: np.ndarray
    """``int64[B, N]``: the control period each invader finished at [-]."""
    steps: np.ndarray
    """``int64[B]``: control periods each game has played [-]."""
    against: np.ndarray
    """``int64[B, N]``: each invader's most constraining guard (its observation's guard)."""
    over: np.ndarray
    """``bool[B]``: whether no invader of the game plays any more."""
    obs: np.ndarray
    """``[B, A, D]``: every learning agent's observation (float64 or float32)."""
    pay: np.ndarray
    """``float64[B, N]``: each invader's distance to T [units]."""


class BatchWorkspace(NamedTuple):
    """One thread's scratch arrays (compiled code does not allocate)."""

    team: TeamWorkspace
    """The pair tables and the assignment's scratch."""
    heads: np.ndarray
    """``float64[8, 8]``: desired headings of the invaders, of the guards [rad], their
    turn-rate commands [rad/s], the learners' headings [rad] of invaders and guards, the
    decision's rewards of invaders and guards."""
    before: np.ndarray
    """``float64[2, 8, 2]``: the invaders' and the guards' positions at the period's start
    [units]."""
    played: np.ndarray
    """``bool[8]``: which invaders played the period."""


def new_batch_workspace() -> BatchWorkspace:
    """A workspace for any batch of games up to 8v8."""
    k = MAX_PLAYERS
    return BatchWorkspace(
        new_team_workspace(),
        np.zeros((8, k)),
        np.zeros((2, k, 2)),
        np.zeros(k, dtype=np.bool_),
    )


@register_jitable
def mean_played(r: np.ndarray, played: np.ndarray, n: int, vals: np.ndarray) -> float:
    """The mean of ``r[i]`` over the invaders that played, summed in NumPy's order.

    ``np.mean`` of up to seven values adds them one by one from 0; of eight, pairwise in two
    groups of four (its unrolled block), so a guard's reward matches the env's to the bit.
    ``vals`` is a ``float64[8]`` scratch.
    """
    count = 0
    for i in range(n):
        if played[i]:
            vals[count] = r[i]
            count += 1
    if count == 0:
        return 0.0
    if count < 8:
        total = 0.0
        for k in range(count):
            total += vals[k]
    else:
        total = ((vals[0] + vals[1]) + (vals[2] + vals[3])) + (
            (vals[4] + vals[5]) + (vals[6] + vals[7])
        )
    return total / count


@register_jitable
def fixed_headings(
    learn_i: bool,
    learn_g: bool,
    invader_kind: int,
    guard_kind: int,
    inv: np.ndarray,
    status: np.ndarray,
    grd: np.ndarray,
    p,
    ws: TeamWorkspace,
    head_i: np.ndarray,
    head_g: np.ndarray,
) -> None:
    """The fixed side's desired headings [rad] (the side that does not learn), from the state.

    Each fixed team fills the pair tables of its own kind (``P*``, or ``M*`` for ``ne-r`` /
    ``optimal-r``); ``straight`` invaders and ``irrational`` guards need none.
    """
    m = grd.shape[0]
    if not learn_i:
        if invader_kind != INVADER_STRAIGHT:
            pair_tables(inv, status, grd, p, ws, invader_kind == INVADER_NE_R)
        invader_headings(invader_kind, inv, status, m, p, ws, head_i)
    if not learn_g:
        if guard_kind != GUARD_IRRATIONAL:
            pair_tables(inv, status, grd, p, ws, guard_kind == GUARD_OPTIMAL_R)
        guard_headings(guard_kind, inv, status, grd, ws, head_g)


@register_jitable
def refresh_against(
    inv: np.ndarray,
    status: np.ndarray,
    grd: np.ndarray,
    p,
    ws: TeamWorkspace,
    against: np.ndarray,
) -> None:
    """Every playing invader's most constraining guard (on ``P*``) into ``against[i]``."""
    n, m = inv.shape[0], grd.shape[0]
    if m == 1:  # one guard constrains every invader: no tables needed
        for i in range(n):
            against[i] = 0
        return
    pair_tables(inv, status, grd, p, ws)
    for i in range(n):
        if status[i] == RUNNING:
            against[i] = constraining_guard(i, m, ws)


@register_jitable
def play_period(
    p,
    learn_i: bool,
    learn_g: bool,
    invader_kind: int,
    guard_kind: int,
    weights: np.ndarray,
    inv: np.ndarray,
    grd: np.ndarray,
    status: np.ndarray,
    finished: np.ndarray,
    steps: int,
    against: np.ndarray,
    head_i: np.ndarray,
    head_g: np.ndarray,
    rew_i: np.ndarray,
    rew_g: np.ndarray,
    bw: BatchWorkspace,
) -> int:
    """One control period of one game; adds the rewards; returns how many invaders still play.

    ``head_i`` / ``head_g`` are the learning sides' desired headings [rad] (the fixed side's
    are chosen here); ``steps`` is the period's number once played.
    """
    n, m = inv.shape[0], grd.shape[0]
    ws = bw.team
    hi, hg, w_i, w_g = bw.heads[0], bw.heads[1], bw.heads[2], bw.heads[3]
    if learn_i:
        for i in range(n):
            hi[i] = head_i[i]
    if learn_g:
        for g in range(m):
            hg[g] = head_g[g]
    fixed_headings(learn_i, learn_g, invader_kind, guard_kind, inv, status, grd, p, ws,
                   hi, hg)  # fmt: skip
    for i in range(n):
        bw.played[i] = status[i] == RUNNING
        bw.before[0, i, 0] = inv[i, 0]
        bw.before[0, i, 1] = inv[i, 1]
    for g in range(m):
        bw.before[1, g, 0] = grd[g, 0]
        bw.before[1, g, 1] = grd[g, 1]
    move_team(inv, status, grd, hi, hg, p, w_i, w_g)
    playing = update_outcomes(inv, status, finished, grd, steps, p)
    r = w_i  # the commands are spent: the rewards of this period go here, w_g is scratch
    for i in range(n):
        r[i] = 0.0
        if bw.played[i]:
            g = against[i]
            r[i] = position_reward(
                bw.before[0, i, 0], bw.before[0, i, 1], bw.before[1, g, 0], bw.before[1, g, 1],
                inv[i, 0], inv[i, 1], grd[g, 0], grd[g, 1],
                p.territory_x, p.territory_y, weights[0], weights[1],
            )  # fmt: skip
            rew_i[i] += r[i]
    guard_r = -mean_played(r, bw.played, n, w_g)
    for g in range(m):
        rew_g[g] += guard_r
    refresh_against(inv, status, grd, p, ws, against)
    return playing


@register_jitable
def learner_headings(
    action_kind: int, actions: np.ndarray, row: int, count: int, out: np.ndarray
) -> None:
    """``count`` agents' desired headings [rad] from ``actions[row:row + count]`` into ``out``.

    ``action_kind``: :data:`DISCRETE` (indices into the eight headings), :data:`UNIT` (``a``
    standing for ``pi a``) or :data:`HEADING` (the heading itself).
    """
    for k in range(count):
        a = actions[row + k]
        if action_kind == DISCRETE:
            out[k] = _HEADINGS[int(a)]
        elif action_kind == UNIT:
            out[k] = math.pi * float(a)
        else:
            out[k] = float(a)


@register_jitable
def batch_step(
    values: np.ndarray,
    lo: int,
    hi: int,
    learn_i: bool,
    learn_g: bool,
    invader_kind: int,
    guard_kind: int,
    hold: int,
    weights: np.ndarray,
    action_kind: int,
    actions: np.ndarray,
    state: bool,
    batch: BatchGames,
    rewards: np.ndarray,
    terminated: np.ndarray,
    truncated: np.ndarray,
    alive: np.ndarray,
    pairs: np.ndarray,
    assignment_values: np.ndarray,
    column_invader: np.ndarray,
    target: np.ndarray,
    assign_floats: np.ndarray,
    assign_ints: np.ndarray,
    heads: np.ndarray,
    before: np.ndarray,
    played: np.ndarray,
) -> None:
    """One decision of games ``lo .. hi - 1``: up to ``hold`` periods each (see the module).

    ``values`` is ``np.array(KernelParams)``, ``weights`` ``(K, J)`` of eq. (12), ``actions``
    ``[B, A]`` the agents' actions (learning invaders first, then learning guards; see
    :func:`learner_headings`). A game with ``over[b]`` set is not played; ``over[b]`` is set
    when no invader of game ``b`` plays any more. Per agent, into ``[B, A]`` arrays: the
    decision's reward, whether it is terminated or truncated, and whether it played
    (``alive``); the observations go to ``batch.obs`` (:func:`observe_game`). The arrays after
    ``alive`` are a :class:`BatchWorkspace`'s, flattened: numba checks every field of a tuple
    argument on each call.
    """
    p = kernel_params_from(values)
    bw = BatchWorkspace(
        TeamWorkspace(pairs, assignment_values, column_invader, target,
                      AssignmentWorkspace(assign_floats, assign_ints)),
        heads, before, played,
    )  # fmt: skip
    inv, grd, status, finished, steps, against, over = batch[:7]
    n, m = inv.shape[1], grd.shape[1]
    head_i, head_g, rew_i, rew_g = heads[4], heads[5], heads[6], heads[7]
    n_i = n if learn_i else 0
    for b in range(lo, hi):
        for i in range(n):
            rew_i[i] = 0.0
        for g in range(m):
            rew_g[g] = 0.0
        was_over = over[b]
        if learn_i:
            for i in range(n):
                alive[b, i] = not was_over and status[b, i] == RUNNING
            learner_headings(action_kind, actions[b], 0, n, head_i)
        if learn_g:
            for g in range(m):
                alive[b, n_i + g] = not was_over
            learner_headings(action_kind, actions[b], n_i, m, head_g)
        if not was_over:
            for _ in range(hold):
                steps[b] += 1
                playing = play_period(
                    p, learn_i, learn_g, invader_kind, guard_kind, weights, inv[b], grd[b],
                    status[b], finished[b], steps[b], against[b], head_i, head_g, rew_i, rew_g,
                    bw,
                )  # fmt: skip
                if playing == 0:
                    over[b] = True
                    break
            observe_game(p, b, learn_i, learn_g, state, batch)
        timeout = False
        for i in range(n):
            timeout = timeout or status[b, i] == TIMEOUT
        if learn_i:
            for i in range(n):
                rewards[b, i] = rew_i[i]
                terminated[b, i] = status[b, i] == CAPTURED or status[b, i] == REACHED
                truncated[b, i] = status[b, i] == TIMEOUT
        if learn_g:
            for g in range(m):
                rewards[b, n_i + g] = rew_g[g]
                terminated[b, n_i + g] = over[b] and not timeout
                truncated[b, n_i + g] = over[b] and timeout


@register_jitable
def observe_game(
    p,
    b: int,
    learn_i: bool,
    learn_g: bool,
    state: bool,
    batch: BatchGames,
) -> None:
    """Every learning agent's observation of game ``b`` into ``batch.obs[b]``.

    Rows of ``obs[b]``: the learning invaders, then the learning guards. ``state``: every pose,
    invaders then guards, positions clipped to the arena, headings wrapped into ``(-pi, pi]``;
    otherwise the fuzzy ``(theta, d1, d2)``: an invader's against the guard in ``against``, a
    guard's against the nearest invader still playing (invader 0 once none plays). ``obs`` may
    be float32 (each float64 value rounded to nearest). ``batch.pay[b, i]`` receives invader
    ``i``'s distance to T [units].
    """
    inv, grd, status, against = batch.inv, batch.grd, batch.status, batch.against
    obs, pay = batch.obs, batch.pay
    n, m = inv.shape[1], grd.shape[1]
    a = p.arena
    tx, ty = p.territory_x, p.territory_y
    gi, gg = inv[b], grd[b]
    for i in range(n):
        pay[b, i] = payoff(gi[i, 0], gi[i, 1], p)
    rows = (n if learn_i else 0) + (m if learn_g else 0)
    if state:
        for row in range(rows):
            for k in range(n + m):
                pose = gi[k] if k < n else gg[k - n]
                obs[b, row, 3 * k] = min(max(pose[0], 0.0), a)
                obs[b, row, 3 * k + 1] = min(max(pose[1], 0.0), a)
                obs[b, row, 3 * k + 2] = wrap_angle(pose[2])
        return
    row = 0
    if learn_i:
        for i in range(n):
            g = against[b, i]
            t, d1, d2 = state_inputs(gi[i, 0], gi[i, 1], gg[g, 0], gg[g, 1], tx, ty, D_LIMIT)
            obs[b, row, 0] = t
            obs[b, row, 1] = d1
            obs[b, row, 2] = d2
            row += 1
    if learn_g:
        for g in range(m):
            i = max(nearest_invader(g, gg, gi, n, status[b]), 0)
            t, d1, d2 = state_inputs(gg[g, 0], gg[g, 1], gi[i, 0], gi[i, 1], tx, ty, D_LIMIT)
            obs[b, row, 0] = t
            obs[b, row, 1] = d1
            obs[b, row, 2] = d2
            row += 1


@register_jitable
def batch_start(
    values: np.ndarray,
    games: np.ndarray,
    learn_i: bool,
    learn_g: bool,
    state: bool,
    batch: BatchGames,
    pairs: np.ndarray,
    assignment_values: np.ndarray,
    column_invader: np.ndarray,
    target: np.ndarray,
    assign_floats: np.ndarray,
    assign_ints: np.ndarray,
) -> None:
    """Start the games in ``games`` from the poses already in ``inv`` / ``grd``; observe them."""
    p = kernel_params_from(values)
    ws = TeamWorkspace(pairs, assignment_values, column_invader, target,
                       AssignmentWorkspace(assign_floats, assign_ints))  # fmt: skip
    inv, grd, status, finished, steps, against, over = batch[:7]
    n = inv.shape[1]
    for k in range(games.shape[0]):
        b = games[k]
        for i in range(n):
            status[b, i] = RUNNING
            finished[b, i] = 0
            against[b, i] = 0
        steps[b] = 0
        over[b] = False
        refresh_against(inv[b], status[b], grd[b], p, ws, against[b])
        observe_game(p, b, learn_i, learn_g, state, batch)


batch_step_compiled = jit.compiled(batch_step)
"""The compiled :func:`batch_step`."""
batch_start_compiled = jit.compiled(batch_start)
"""The compiled :func:`batch_start`."""
