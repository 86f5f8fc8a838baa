"""Learning invaders in a team game on the kinematic model (docs/rules.md §6).

One table (FQL's Q-table, or the actor-critic's actor and critic) is shared by all ``N``
invaders of a homogeneous team. Each invader still playing fuzzifies its own state
``(theta, d1, d2)`` against its most constraining guard (:func:`sim.team.rules.constraining_guard`,
the guard the benchmark ``ne`` invader plays against) and is rewarded by eq. (12) against the
guard it chose against; the learners' steps are applied to the shared table in invader-index
order; an invader that has finished stops learning.

The per-invader steps are the 1v1 learners' own ``register_jitable`` functions
(:mod:`learning.fql`, :mod:`learning.facl`), run on per-invader views of one workspace:

- FQL: every invader chooses from the table as it stands at ``t`` (in index order, each
  drawing its uniforms from the one stream); once all have moved, invader 0 learns, then
  invader 1 values its next state with the table invader 0 has just changed, and so on;
- actor-critic: at each decision step every invader decides in index order (settling its own
  pending decision first, so a later invader decides with the actor an earlier one changed);
  each step's reward is added to each invader's pending decision.

:func:`team_fql_kernel` / :func:`team_facl_kernel` are whole games as one loop, compiled as
:data:`team_fql_compiled` / :data:`team_facl_compiled`; :func:`play_team_learning_game` is the
readable per-step form through any :class:`sim.team.backend.TeamBackend`, the players as
policy objects (:class:`TeamFQL`, :class:`TeamACL`). Both compose :func:`team_fql_act`,
:func:`team_fql_learn`, :func:`team_facl_act` and :func:`team_facl_learn` in the same order
with the same draws, and a test keeps them bit-identical; ``1v1`` is the 1v1 learner's game.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from learning.facl import (
    SLOT_HEADING,
    ACFactors,
    ACPolicy,
    ACWorkspace,
    after_step,
    decide,
    is_learning,
    reset_ac_workspace,
)
from learning.fql import (
    DRAW_BLOCK,
    DRAWS_PER_STEP,
    FQLPolicy,
    StepFactors,
    Workspace,
    adopt_next,
    fql_act,
    fql_learn,
    top_up,
)
from learning.fuzzy import MAX_FIRING, RuleBase
from learning.kernels.common import ac_floats, fql_floats
from sim.core.config import GameConfig, KernelParams
from sim.core.inputs import position_reward
from sim.core.rules import OUTCOME_NAMES, RUNNING, payoff
from sim.team.backend import TeamBackend
from sim.team.game import TeamGuards, TeamRecord, record_state
from sim.team.rules import (
    MAX_PLAYERS,
    TeamWorkspace,
    constraining_guard,
    guard_team_headings,
    move_team,
    new_team_workspace,
    pair_tables,
    steer_team,
    update_outcomes,
)
from sim.util import jit
from sim.util.jit import register_jitable

# -- workspaces -------------------------------------------------------------------------------


class TeamFQLWorkspace(NamedTuple):
    """Scratch and running state of a team of FQL invaders (rows are invaders)."""

    idx: np.ndarray
    """``int64[8, 8]``: each invader's firing rules."""
    w: np.ndarray
    """``float64[8, 8]``: their strengths."""
    act: np.ndarray
    """``int64[8, 8]``: the action chosen for each."""
    idx_next: np.ndarray
    """``int64[8, 8]``: firing rules of each invader's next state."""
    w_next: np.ndarray
    """``float64[8, 8]``: their strengths."""
    draws: np.ndarray
    """``float64[DRAW_BLOCK]``: buffered uniforms, one stream for the whole team."""
    cursor: np.ndarray
    """``int64[1]``: the next unused uniform."""
    fired: np.ndarray
    """``int64[8]``: firing rules already known for the current state (-1: fuzzify)."""
    n_fired: np.ndarray
    """``int64[8]``: firing rules of the choice awaiting its update."""
    q_taken: np.ndarray
    """``float64[8]``: ``Q(x_t)`` of that choice."""
    guard_of: np.ndarray
    """``int64[8]``: the guard each invader chose against at ``t``."""
    before: np.ndarray
    """``float64[2, 8, 3]``: invader and guard poses at ``t`` (for the reward)."""
    was_playing: np.ndarray
    """``int64[8]``: 1 for an invader that played the step."""


def new_team_fql_workspace() -> TeamFQLWorkspace:
    """A workspace for any team up to 8 invaders and 8 guards, no uniforms buffered."""
    k, f = MAX_PLAYERS, MAX_FIRING
    return TeamFQLWorkspace(
        np.zeros((k, f), dtype=np.int64),
        np.zeros((k, f)),
        np.zeros((k, f), dtype=np.int64),
        np.zeros((k, f), dtype=np.int64),
        np.zeros((k, f)),
        np.zeros(DRAW_BLOCK),
        np.full(1, DRAW_BLOCK, dtype=np.int64),
        np.full(k, -1, dtype=np.int64),
        np.zeros(k, dtype=np.int64),
        np.zeros(k),
        np.zeros(k, dtype=np.int64),
        np.zeros((2, k, 3)),
        np.zeros(k, dtype=np.int64),
    )


@register_jitable
def fql_view(tw: TeamFQLWorkspace, i: int) -> Workspace:
    """Invader ``i``'s :class:`learning.fql.Workspace` (views; the uniforms are the team's)."""
    return Workspace(tw.idx[i], tw.w[i], tw.act[i], tw.idx_next[i], tw.w_next[i], tw.draws,
                     tw.cursor)  # fmt: skip


@register_jitable
def reset_team_fql(tw: TeamFQLWorkspace) -> None:
    """The start of a game: no buffered uniforms (as the 1v1 loop), every state unknown."""
    tw.cursor[0] = DRAW_BLOCK
    tw.fired[:] = -1


class TeamACWorkspace(NamedTuple):
    """Scratch and running state of a team of actor-critic invaders (rows are invaders)."""

    idx: np.ndarray
    """``int64[8, 8]``: firing rules of each invader's last decision."""
    w: np.ndarray
    """``float64[8, 8]``: their strengths."""
    hidx: np.ndarray
    """``int64[8, 2]``: heading sets of that decision."""
    hw: np.ndarray
    """``float64[8, 2]``: their memberships."""
    trace_v: np.ndarray
    """``float64[8, n_rules * heading_sets]``: each invader's critic traces."""
    trace_a: np.ndarray
    """``float64[8, n_rules]``: each invader's actor traces."""
    state: np.ndarray
    """``float64[8, 4]``: each invader's pending decision (see :class:`ACWorkspace`)."""
    guard_of: np.ndarray
    """``int64[8]``: the guard each invader plays against at ``t``."""
    before: np.ndarray
    """``float64[2, 8, 3]``: invader and guard poses at ``t``."""
    was_playing: np.ndarray
    """``int64[8]``: 1 for an invader that played the step."""


def new_team_ac_workspace(n_rules: int, heading_sets: int) -> TeamACWorkspace:
    """A workspace for tables of ``n_rules`` rules and ``heading_sets`` heading sets."""
    k = MAX_PLAYERS
    return TeamACWorkspace(
        np.zeros((k, MAX_FIRING), dtype=np.int64),
        np.zeros((k, MAX_FIRING)),
        np.zeros((k, 2), dtype=np.int64),
        np.zeros((k, 2)),
        np.zeros((k, n_rules * heading_sets)),
        np.zeros((k, n_rules)),
        np.zeros((k, 4)),
        np.zeros(k, dtype=np.int64),
        np.zeros((2, k, 3)),
        np.zeros(k, dtype=np.int64),
    )


@register_jitable
def ac_view(tw: TeamACWorkspace, i: int) -> ACWorkspace:
    """Invader ``i``'s :class:`learning.facl.ACWorkspace` (views)."""
    return ACWorkspace(tw.idx[i], tw.w[i], tw.hidx[i], tw.hw[i], tw.trace_v[i], tw.trace_a[i],
                       tw.state[i])  # fmt: skip


@register_jitable
def reset_team_ac(tw: TeamACWorkspace) -> None:
    """The start of a game: every invader's traces and pending decision forgotten."""
    for i in range(tw.state.shape[0]):
        reset_ac_workspace(ac_view(tw, i))


@register_jitable
def _remember(inv: np.ndarray, status: np.ndarray, grd: np.ndarray, before, was) -> None:
    """Keep the poses at ``t`` and who plays the step (the learners' rewards need them)."""
    n, m = inv.shape[0], grd.shape[0]
    for i in range(n):
        was[i] = 1 if status[i] == RUNNING else 0
        for k in range(3):
            before[0, i, k] = inv[i, k]
    for g in range(m):
        for k in range(3):
            before[1, g, k] = grd[g, k]


# -- the team learners' steps -----------------------------------------------------------------


@register_jitable
def team_fql_act(
    q: np.ndarray,
    rb: RuleBase,
    f: StepFactors,
    inv: np.ndarray,
    status: np.ndarray,
    grd: np.ndarray,
    p: KernelParams,
    ws: TeamWorkspace,
    tw: TeamFQLWorkspace,
    rng,
    out: np.ndarray,
) -> None:
    """Every playing invader's FQL heading [rad] into ``out[i]``, in index order.

    Fills the pair tables (``ws``), takes each invader's most constraining guard and runs
    :func:`learning.fql.fql_act` against it, topping the team's uniforms up before each.
    Remembers the poses and who plays for :func:`team_fql_learn`.
    """
    n, m = inv.shape[0], grd.shape[0]
    pair_tables(inv, status, grd, p, ws)
    _remember(inv, status, grd, tw.before, tw.was_playing)
    for i in range(n):
        if status[i] != RUNNING:
            continue
        g = constraining_guard(i, m, ws)
        tw.guard_of[i] = g
        view = fql_view(tw, i)
        if DRAW_BLOCK - tw.cursor[0] < DRAWS_PER_STEP:
            top_up(rng, view)
        fired, heading, q_taken = fql_act(
            q, rb, f, inv[i, 0], inv[i, 1], grd[g, 0], grd[g, 1], p, view, tw.fired[i]
        )
        tw.n_fired[i] = fired
        tw.q_taken[i] = q_taken
        out[i] = heading


@register_jitable
def team_fql_learn(
    q: np.ndarray,
    rb: RuleBase,
    f: StepFactors,
    inv: np.ndarray,
    status: np.ndarray,
    grd: np.ndarray,
    p: KernelParams,
    ws: TeamWorkspace,
    tw: TeamFQLWorkspace,
) -> None:
    """Update the shared ``q`` for every invader that played the step, in index order.

    ``inv`` / ``grd`` are the poses at ``t + 1`` and ``status`` the outcomes after the step.
    Each invader's reward (eq. 12) is taken against the guard it chose against; ``Q*`` of its
    next state against its most constraining guard there (0 once it has finished), whose
    firing rules its next choice then reuses.
    """
    n, m = inv.shape[0], grd.shape[0]
    pair_tables(inv, status, grd, p, ws)
    tx, ty = p.territory_x, p.territory_y
    b = tw.before
    for i in range(n):
        if tw.was_playing[i] == 0:
            continue
        g0 = tw.guard_of[i]
        r = position_reward(
            b[0, i, 0], b[0, i, 1], b[1, g0, 0], b[1, g0, 1],
            inv[i, 0], inv[i, 1], grd[g0, 0], grd[g0, 1], tx, ty, f.reward_k, f.reward_j,
        )  # fmt: skip
        done = status[i] != RUNNING
        g1 = 0 if done else constraining_guard(i, m, ws)
        view = fql_view(tw, i)
        fired = fql_learn(
            q, rb, f, view, tw.n_fired[i], tw.q_taken[i], r,
            inv[i, 0], inv[i, 1], grd[g1, 0], grd[g1, 1], done, p,
        )  # fmt: skip
        adopt_next(view, fired)
        tw.fired[i] = fired


@register_jitable
def team_facl_act(
    actor: np.ndarray,
    critic: np.ndarray,
    rb: RuleBase,
    f: ACFactors,
    inv: np.ndarray,
    status: np.ndarray,
    grd: np.ndarray,
    p: KernelParams,
    ws: TeamWorkspace,
    tw: TeamACWorkspace,
    rng,
    step: int,
    out: np.ndarray,
) -> None:
    """Every playing invader's held heading [rad] into ``out[i]``, in index order.

    At a decision step (``step % f.hold == 0``) each invader decides
    (:func:`learning.facl.decide`) against its most constraining guard, drawing its
    exploration from ``rng``; in between it holds its heading. The reward of every step is
    taken against the step's most constraining guard (:func:`team_facl_learn`).
    """
    n, m = inv.shape[0], grd.shape[0]
    pair_tables(inv, status, grd, p, ws)
    _remember(inv, status, grd, tw.before, tw.was_playing)
    learning = is_learning(f)
    for i in range(n):
        if status[i] != RUNNING:
            continue
        g = constraining_guard(i, m, ws)
        tw.guard_of[i] = g
        view = ac_view(tw, i)
        if step % f.hold == 0:
            decide(actor, critic, rb, f, inv[i, 0], inv[i, 1], inv[i, 2], grd[g, 0], grd[g, 1],
                   p, view, rng, learning)  # fmt: skip
        out[i] = view.state[SLOT_HEADING]


@register_jitable
def team_facl_learn(
    actor: np.ndarray,
    critic: np.ndarray,
    f: ACFactors,
    inv: np.ndarray,
    status: np.ndarray,
    grd: np.ndarray,
    p: KernelParams,
    tw: TeamACWorkspace,
) -> None:
    """Add the step's reward to each playing invader's decision, in index order.

    ``inv`` / ``grd`` are the poses at ``t + 1``; an invader that has just finished settles
    its pending decision (:func:`learning.facl.after_step`).
    """
    n = inv.shape[0]
    b = tw.before
    for i in range(n):
        if tw.was_playing[i] == 0:
            continue
        g = tw.guard_of[i]
        after_step(
            actor, critic, f, ac_view(tw, i), 1.0,
            b[0, i, 0], b[0, i, 1], b[1, g, 0], b[1, g, 1],
            inv[i, 0], inv[i, 1], grd[g, 0], grd[g, 1], status[i] != RUNNING, p,
        )  # fmt: skip


# -- the compiled whole games -----------------------------------------------------------------


@register_jitable
def _record_commands(trajectory, step, n, m, w_i, w_g) -> None:
    base = 3 * (n + m)
    for i in range(n):
        trajectory[step, base + i] = w_i[i]
    for g in range(m):
        trajectory[step, base + n + g] = w_g[g]


@register_jitable
def team_fql_kernel(
    p: KernelParams,
    guard_kind: int,
    inv: np.ndarray,
    grd: np.ndarray,
    status: np.ndarray,
    finished: np.ndarray,
    q: np.ndarray,
    rb: RuleBase,
    f: StepFactors,
    rng,
    ws: TeamWorkspace,
    tw: TeamFQLWorkspace,
    heads: np.ndarray,
    trajectory: np.ndarray,
) -> int:
    """One team game of FQL invaders sharing ``q``; returns the control steps.

    As :func:`sim.team.game.team_game_kernel` (``inv``, ``grd``, ``status``, ``finished``,
    ``heads``, ``trajectory``), the invaders choosing by :func:`team_fql_act` and, when
    ``f.alpha > 0``, updating ``q`` in place by :func:`team_fql_learn` after every step.
    """
    n, m = inv.shape[0], grd.shape[0]
    record = trajectory.shape[0] > 0
    learning = f.alpha > 0.0
    head_i, head_g, w_i, w_g = heads[0], heads[1], heads[2], heads[3]
    reset_team_fql(tw)
    if record:
        record_state(trajectory, 0, inv, n, grd, m)
    steps = 0
    playing = n
    while playing > 0:
        team_fql_act(q, rb, f, inv, status, grd, p, ws, tw, rng, head_i)
        # The learners' tables hold P*; an optimal-r guard team fills its own (of M*).
        guard_team_headings(guard_kind, False, inv, status, grd, p, ws, head_g)
        move_team(inv, status, grd, head_i, head_g, p, w_i, w_g)
        if record:
            _record_commands(trajectory, steps, n, m, w_i, w_g)
        steps += 1
        playing = update_outcomes(inv, status, finished, grd, steps, p)
        if learning:
            team_fql_learn(q, rb, f, inv, status, grd, p, ws, tw)
        if record:
            record_state(trajectory, steps, inv, n, grd, m)
    return steps


team_fql_compiled = jit.compiled(team_fql_kernel)
"""The compiled :func:`team_fql_kernel`."""


@register_jitable
def team_facl_kernel(
    p: KernelParams,
    guard_kind: int,
    inv: np.ndarray,
    grd: np.ndarray,
    status: np.ndarray,
    finished: np.ndarray,
    actor: np.ndarray,
    critic: np.ndarray,
    rb: RuleBase,
    f: ACFactors,
    rng,
    ws: TeamWorkspace,
    tw: TeamACWorkspace,
    heads: np.ndarray,
    trajectory: np.ndarray,
) -> int:
    """:func:`team_fql_kernel` for actor-critic invaders sharing ``actor`` and ``critic``."""
    n, m = inv.shape[0], grd.shape[0]
    record = trajectory.shape[0] > 0
    learning = is_learning(f)
    head_i, head_g, w_i, w_g = heads[0], heads[1], heads[2], heads[3]
    reset_team_ac(tw)
    if record:
        record_state(trajectory, 0, inv, n, grd, m)
    steps = 0
    playing = n
    while playing > 0:
        team_facl_act(actor, critic, rb, f, inv, status, grd, p, ws, tw, rng, steps, head_i)
        # The learners' tables hold P*; an optimal-r guard team fills its own (of M*).
        guard_team_headings(guard_kind, False, inv, status, grd, p, ws, head_g)
        move_team(inv, status, grd, head_i, head_g, p, w_i, w_g)
        if record:
            _record_commands(trajectory, steps, n, m, w_i, w_g)
        steps += 1
        playing = update_outcomes(inv, status, finished, grd, steps, p)
        if learning:
            team_facl_learn(actor, critic, f, inv, status, grd, p, tw)
        if record:
            record_state(trajectory, steps, inv, n, grd, m)
    return steps


team_facl_compiled = jit.compiled(team_facl_kernel)
"""The compiled :func:`team_facl_kernel`."""


def _team_record(inv, status, finished, steps, p, m, trajectory) -> TeamRecord:
    n = len(inv)
    return TeamRecord(
        outcomes=tuple(OUTCOME_NAMES[int(s)] for s in status),
        payoffs=tuple(float(payoff(inv[i, 0], inv[i, 1], p)) for i in range(n)),
        invader_steps=tuple(int(s) for s in finished),
        steps=int(steps),
        dt=p.dt,
        n_guards=m,
        trajectory=trajectory,
    )


_NO_TRAJECTORY = {k: np.zeros((0, 4 * k)) for k in range(2, 2 * MAX_PLAYERS + 1)}


class CompiledTeamLearning:
    """Plays team games of learning invaders through the compiled loops, one workspace each.

    ``tables`` are ``(q,)`` for FQL or ``(actor, critic)`` for the actor-critic, updated in
    place when the factors learn. Not thread-safe: give each thread its own instance.
    """

    def __init__(
        self, rule_base: RuleBase, heading_sets: int = 1, config: GameConfig | None = None
    ):
        self.config = config or GameConfig()
        self.rule_base = rule_base
        self._p = self.config.kernel()
        self._ws = new_team_workspace()
        self._fql = new_team_fql_workspace()
        self._ac = new_team_ac_workspace(rule_base.n_rules, heading_sets)
        self._heads = np.zeros((4, MAX_PLAYERS))

    def play(
        self,
        guard_kind: int,
        inv: np.ndarray,
        grd: np.ndarray,
        tables: tuple[np.ndarray, ...],
        factors: StepFactors | ACFactors,
        rng: np.random.Generator,
        record: bool = False,
    ) -> TeamRecord:
        """One game from the start poses ``inv`` / ``grd`` (copied) [units, rad]."""
        inv = np.array(inv, dtype=np.float64).reshape(-1, 3)
        grd = np.array(grd, dtype=np.float64).reshape(-1, 3)
        n, m = len(inv), len(grd)
        status = np.zeros(n, dtype=np.int64)
        finished = np.zeros(n, dtype=np.int64)
        trajectory = (
            np.zeros((self._p.max_steps + 1, 4 * (n + m))) if record else _NO_TRAJECTORY[n + m]
        )
        if len(tables) == 1:
            f = fql_floats(factors)
            steps = team_fql_compiled(
                self._p, int(guard_kind), inv, grd, status, finished, tables[0], self.rule_base,
                f, rng, self._ws, self._fql, self._heads, trajectory,
            )  # fmt: skip
        else:
            actor, critic = tables
            if actor.shape != (self.rule_base.n_rules,) or critic.size != self._ac.trace_v[0].size:
                raise ValueError(
                    f"actor-critic tables: shapes {actor.shape}, {critic.shape} do not fit this "
                    f"player's workspace"
                )
            steps = team_facl_compiled(
                self._p, int(guard_kind), inv, grd, status, finished, actor, critic,
                self.rule_base, ac_floats(factors), rng, self._ws, self._ac, self._heads,
                trajectory,
            )  # fmt: skip
        kept = trajectory[: steps + 1].copy() if record else None
        return _team_record(inv, status, finished, steps, self._p, m, kept)


# -- the readable per-step form ---------------------------------------------------------------


team_fql_act_compiled = jit.compiled(team_fql_act)
team_fql_learn_compiled = jit.compiled(team_fql_learn)
team_facl_act_compiled = jit.compiled(team_facl_act)
team_facl_learn_compiled = jit.compiled(team_facl_learn)


class TeamFQL(FQLPolicy):
    """FQL invaders sharing ``q``: a per-step policy for :func:`play_team_learning_game`.

    It learns when ``factors.alpha > 0`` (see :class:`learning.fql.FQLPolicy`).
    """

    def _setup(self, config: GameConfig, compiled: bool) -> None:
        self.factors = fql_floats(self.factors)
        self._ws = new_team_workspace()
        self._tw = new_team_fql_workspace()
        self._act = team_fql_act_compiled if compiled else team_fql_act
        self._learn = team_fql_learn_compiled if compiled else team_fql_learn
        self.learning = self.factors.alpha > 0.0

    def reset(self) -> None:
        """A new game."""
        reset_team_fql(self._tw)

    def headings(
        self, inv: np.ndarray, status: np.ndarray, grd: np.ndarray, step: int, out: np.ndarray
    ) -> None:
        """Desired headings [rad] of the invaders still playing at control step ``step``."""
        self._act(self.q, self.rule_base, self.factors, inv, status, grd, self._p, self._ws,
                  self._tw, self.rng, out)  # fmt: skip

    def observe(self, inv: np.ndarray, status: np.ndarray, grd: np.ndarray) -> None:
        """Learn from the step just played (poses at ``t + 1``, outcomes after it)."""
        if self.learning:
            self._learn(self.q, self.rule_base, self.factors, inv, status, grd, self._p,
                        self._ws, self._tw)  # fmt: skip


class TeamACL(ACPolicy):
    """A team of actor-critic invaders sharing ``actor`` and ``critic`` (see ``ACPolicy``)."""

    def _setup(self, compiled: bool) -> None:
        self.factors = ac_floats(self.factors)
        self._ws = new_team_workspace()
        self._tw = new_team_ac_workspace(self.rule_base.n_rules, self.critic.shape[1])
        self._act = team_facl_act_compiled if compiled else team_facl_act
        self._learn = team_facl_learn_compiled if compiled else team_facl_learn
        self.learning = bool(is_learning(self.factors))

    def reset(self) -> None:
        """A new game."""
        reset_team_ac(self._tw)

    def headings(
        self, inv: np.ndarray, status: np.ndarray, grd: np.ndarray, step: int, out: np.ndarray
    ) -> None:
        """Held headings [rad] of the invaders still playing at control step ``step``."""
        self._act(self.actor, self.critic, self.rule_base, self.factors, inv, status, grd,
                  self._p, self._ws, self._tw, self.rng, step, out)  # fmt: skip

    def observe(self, inv: np.ndarray, status: np.ndarray, grd: np.ndarray) -> None:
        """Add the step just played to each invader's decision (poses at ``t + 1``)."""
        if self.learning:
            self._learn(self.actor, self.critic, self.factors, inv, status, grd, self._p,
                        self._tw)  # fmt: skip


def play_team_learning_game(
    backend: TeamBackend,
    learners: TeamFQL | TeamACL,
    guards: TeamGuards,
    invader_starts: np.ndarray,
    guard_starts: np.ndarray,
) -> TeamRecord:
    """Play one team game of learning invaders step by step through ``backend``.

    The players choose from the poses the backend reports as seen and the learners learn
    from them; the rules judge its true poses (docs/rules.md §6). On the kinematic backend
    this is the compiled loop's game to the bit.
    """
    p = backend.config.kernel()
    inv, grd, seen_inv, seen_grd, _ = backend.reset(invader_starts, guard_starts)
    n, m = len(inv), len(grd)
    status = np.full(n, RUNNING, dtype=np.int64)
    finished = np.zeros(n, dtype=np.int64)
    head_i, head_g = np.zeros(n), np.zeros(m)
    w_i, w_g = np.zeros(n), np.zeros(m)
    rows = [np.concatenate([inv.ravel(), grd.ravel(), np.full(n + m, math.nan)])]
    learners.reset()
    steps = 0
    playing = n
    while playing > 0:
        learners.headings(seen_inv, status, seen_grd, steps, head_i)
        guards.headings(seen_inv, status, seen_grd, head_g)
        steer_team(seen_inv, status, seen_grd, head_i, head_g, p, w_i, w_g)
        inv, grd, seen_inv, seen_grd, _ = backend.step(w_i, w_g, status == RUNNING)
        rows[-1][3 * (n + m) :] = np.concatenate([w_i, w_g])
        steps += 1
        playing = update_outcomes(inv, status, finished, grd, steps, p)
        learners.observe(seen_inv, status, seen_grd)
        rows.append(np.concatenate([inv.ravel(), grd.ravel(), np.full(n + m, math.nan)]))
    return _team_record(inv, status, finished, steps, p, m, np.array(rows))
