"""Compiled games with a learning guard: against a fixed invader, or both sides learning.

:func:`play_fql_pair_kernel` and :func:`play_facl_pair_kernel` play one kinematic game whose
guard is the FQL (or actor-critic) guard of :mod:`learning.guard`, and whose invader is a
fixed strategy (a :data:`sim.core.policies.FIXED_INVADERS` code) or, for the code
:data:`LEARNING_INVADER`, the same learner on the invader's side. Each side learns when its
factors have a step size and draws only from its own generator, so either may be frozen
(greedy factors) while the other trains: the best responses of an exploitability test.
They compose the same ``register_jitable`` pieces in the same order as
:func:`sim.core.game.play_game` with :class:`learning.guard.FQLGuard` /
:class:`~learning.guard.ACGuard` and the invader learners' per-step policies;
``tests/learning/test_guard.py`` checks it.
"""

from __future__ import annotations

import numpy as np

from learning import facl, fql
from learning.fuzzy import RuleBase, default_rule_base
from learning.guard import FRAME_RELATIVE, guard_decide, guard_fql_act, guard_heading_now
from learning.kernels.common import ac_floats, fql_floats, play_step, record_pose
from sim.core.config import GameConfig, KernelParams
from sim.core.inputs import position_reward
from sim.core.policies import INVADER_FQL, Pose, fixed_invader_heading, pose_array
from sim.core.record import TRAJECTORY_COLUMNS, GameRecord, record_from_buffer
from sim.core.rules import RUNNING, payoff
from sim.util import jit
from sim.util.jit import register_jitable

LEARNING_INVADER = INVADER_FQL
"""Invader code of the kernels' learning invader (the kernel's own learner)."""


@register_jitable
def play_fql_pair_kernel(
    p: KernelParams,
    invader_kind: int,
    frame: int,
    start: np.ndarray,
    rb: RuleBase,
    q_i: np.ndarray,
    f_i: fql.StepFactors,
    rng_i,
    ws_i: fql.Workspace,
    q_g: np.ndarray,
    f_g: fql.StepFactors,
    rng_g,
    ws_g: fql.Workspace,
    trajectory: np.ndarray,
) -> tuple[int, int, float]:
    """One game of the FQL guard (``q_g``) against a fixed or the FQL invader (``q_i``).

    Returns ``(outcome code, steps, payoff [units])``; ``start`` as
    :func:`sim.core.policies.pose_array`; ``trajectory`` as in
    :func:`learning.kernels.pair.play_game_kernel`.
    """
    ix, iy, iphi = start[0], start[1], start[2]
    gx, gy, gphi = start[3], start[4], start[5]
    record = trajectory.shape[0] > 0
    fql_i = invader_kind == LEARNING_INVADER
    learn_i = fql_i and f_i.alpha > 0.0
    learn_g = f_g.alpha > 0.0
    ws_i.cursor[0] = fql.DRAW_BLOCK
    ws_g.cursor[0] = fql.DRAW_BLOCK
    n_i = n_g = 0
    fired_i = fired_g = -1
    qt_i = qt_g = 0.0
    if record:
        record_pose(trajectory, 0, ix, iy, iphi, gx, gy, gphi)
    steps = 0
    code = RUNNING
    tx, ty = p.territory_x, p.territory_y
    while code == RUNNING:
        if fql_i:
            if fql.DRAW_BLOCK - ws_i.cursor[0] < fql.DRAWS_PER_STEP:
                fql.top_up(rng_i, ws_i)
            n_i, desired_i, qt_i = fql.fql_act(q_i, rb, f_i, ix, iy, gx, gy, p, ws_i, fired_i)
        else:
            desired_i = fixed_invader_heading(invader_kind, ix, iy, gx, gy, p)
        if fql.DRAW_BLOCK - ws_g.cursor[0] < fql.DRAWS_PER_STEP:
            fql.top_up(rng_g, ws_g)
        n_g, desired_g, qt_g = guard_fql_act(q_g, rb, f_g, ix, iy, gx, gy, p, ws_g, fired_g, frame)
        nix, niy, niphi, ngx, ngy, ngphi, code = play_step(
            p, desired_i, desired_g, ix, iy, iphi, gx, gy, gphi, trajectory, steps, record
        )
        steps += 1
        done = code != RUNNING
        if learn_i:
            r = position_reward(
                ix, iy, gx, gy, nix, niy, ngx, ngy, tx, ty, f_i.reward_k, f_i.reward_j
            )
            fired_i = fql.fql_learn(q_i, rb, f_i, ws_i, n_i, qt_i, r, nix, niy, ngx, ngy, done, p)
            fql.adopt_next(ws_i, fired_i)
        if learn_g:
            r = -position_reward(
                ix, iy, gx, gy, nix, niy, ngx, ngy, tx, ty, f_g.reward_k, f_g.reward_j
            )
            # the guard's inputs are the invader's with the players exchanged
            fired_g = fql.fql_learn(q_g, rb, f_g, ws_g, n_g, qt_g, r, ngx, ngy, nix, niy, done, p)
            fql.adopt_next(ws_g, fired_g)
        ix, iy, iphi, gx, gy, gphi = nix, niy, niphi, ngx, ngy, ngphi
    return code, steps, payoff(ix, iy, p)


@register_jitable
def play_facl_pair_kernel(
    p: KernelParams,
    invader_kind: int,
    frame: int,
    start: np.ndarray,
    rb: RuleBase,
    actor_i: np.ndarray,
    critic_i: np.ndarray,
    f_i: facl.ACFactors,
    rng_i,
    ws_i: facl.ACWorkspace,
    actor_g: np.ndarray,
    critic_g: np.ndarray,
    f_g: facl.ACFactors,
    rng_g,
    ws_g: facl.ACWorkspace,
    trajectory: np.ndarray,
) -> tuple[int, int, float]:
    """One game of the actor-critic guard against a fixed or the actor-critic invader.

    Each side decides every its own ``f.hold`` control steps; returns as
    :func:`play_fql_pair_kernel`.
    """
    ix, iy, iphi = start[0], start[1], start[2]
    gx, gy, gphi = start[3], start[4], start[5]
    record = trajectory.shape[0] > 0
    ac_i = invader_kind == LEARNING_INVADER
    learn_i = ac_i and facl.is_learning(f_i)
    learn_g = facl.is_learning(f_g)
    facl.reset_ac_workspace(ws_i)
    facl.reset_ac_workspace(ws_g)
    desired_i = 0.0
    if record:
        record_pose(trajectory, 0, ix, iy, iphi, gx, gy, gphi)
    steps = 0
    code = RUNNING
    while code == RUNNING:
        if ac_i:
            if steps % f_i.hold == 0:
                desired_i = facl.decide(
                    actor_i, critic_i, rb, f_i, ix, iy, iphi, gx, gy, p, ws_i, rng_i, learn_i
                )
        else:
            desired_i = fixed_invader_heading(invader_kind, ix, iy, gx, gy, p)
        if steps % f_g.hold == 0:
            guard_decide(actor_g, critic_g, rb, f_g, ix, iy, gx, gy, gphi, p, ws_g, rng_g, learn_g)
        desired_g = guard_heading_now(ws_g, frame, ix, iy, gx, gy, p)
        nix, niy, niphi, ngx, ngy, ngphi, code = play_step(
            p, desired_i, desired_g, ix, iy, iphi, gx, gy, gphi, trajectory, steps, record
        )
        steps += 1
        done = code != RUNNING
        if learn_i:
            facl.after_step(
                actor_i, critic_i, f_i, ws_i, 1.0, ix, iy, gx, gy, nix, niy, ngx, ngy, done, p
            )
        if learn_g:
            facl.after_step(
                actor_g, critic_g, f_g, ws_g, -1.0, ix, iy, gx, gy, nix, niy, ngx, ngy, done, p
            )
        ix, iy, iphi, gx, gy, gphi = nix, niy, niphi, ngx, ngy, ngphi
    return code, steps, payoff(ix, iy, p)


@register_jitable
def play_mixed_pair_kernel(
    p: KernelParams,
    invader_fql: bool,
    frame: int,
    start: np.ndarray,
    rb: RuleBase,
    q: np.ndarray,
    f_q: fql.StepFactors,
    rng_q,
    ws_q: fql.Workspace,
    actor: np.ndarray,
    critic: np.ndarray,
    f_ac: facl.ACFactors,
    rng_ac,
    ws_ac: facl.ACWorkspace,
    no_trajectory: np.ndarray,
) -> tuple[int, int, float]:
    """One greedy game of an FQL table against an actor-critic one, of either side.

    ``invader_fql``: the FQL table (``q``) is the invader and the actor-critic
    (``actor``, ``critic``) the guard; else the other way round. Neither side learns
    (greedy factors); each draws from its own generator as in :func:`play_fql_pair_kernel`
    and :func:`play_facl_pair_kernel`, so a game is the one :func:`sim.core.game.play_game` plays
    with the two tables' per-step policies (``no_trajectory``: an empty trajectory buffer,
    never written: compiled code allocates nothing). Returns ``(outcome code, steps, payoff
    [units])``.
    """
    ix, iy, iphi = start[0], start[1], start[2]
    gx, gy, gphi = start[3], start[4], start[5]
    ws_q.cursor[0] = fql.DRAW_BLOCK
    facl.reset_ac_workspace(ws_ac)
    desired_i = 0.0
    steps = 0
    code = RUNNING
    while code == RUNNING:
        if fql.DRAW_BLOCK - ws_q.cursor[0] < fql.DRAWS_PER_STEP:
            fql.top_up(rng_q, ws_q)
        if invader_fql:
            _, desired_i, _ = fql.fql_act(q, rb, f_q, ix, iy, gx, gy, p, ws_q, -1)
            if steps % f_ac.hold == 0:
                guard_decide(actor, critic, rb, f_ac, ix, iy, gx, gy, gphi, p, ws_ac, rng_ac, False)
            desired_g = guard_heading_now(ws_ac, frame, ix, iy, gx, gy, p)
        else:
            if steps % f_ac.hold == 0:
                desired_i = facl.decide(
                    actor, critic, rb, f_ac, ix, iy, iphi, gx, gy, p, ws_ac, rng_ac, False
                )
            _, desired_g, _ = guard_fql_act(q, rb, f_q, ix, iy, gx, gy, p, ws_q, -1, frame)
        nix, niy, niphi, ngx, ngy, ngphi, code = play_step(
            p, desired_i, desired_g, ix, iy, iphi, gx, gy, gphi, no_trajectory, steps, False
        )
        steps += 1
        ix, iy, iphi, gx, gy, gphi = nix, niy, niphi, ngx, ngy, ngphi
    return code, steps, payoff(ix, iy, p)


play_fql_pair_compiled = jit.compiled(play_fql_pair_kernel)
"""The compiled :func:`play_fql_pair_kernel`."""
play_facl_pair_compiled = jit.compiled(play_facl_pair_kernel)
"""The compiled :func:`play_facl_pair_kernel`."""
play_mixed_pair_compiled = jit.compiled(play_mixed_pair_kernel)
"""The compiled :func:`play_mixed_pair_kernel`."""


class MixedPairGames:
    """Greedy games of an FQL table against an actor-critic table, compiled. Not thread-safe.

    ``heading_sets`` sizes the actor-critic's critic.
    """

    def __init__(self, heading_sets: int = 8, config: GameConfig | None = None) -> None:
        self.config = config or GameConfig()
        self.rule_base = default_rule_base()
        self._p = self.config.kernel()
        self._ws_q = fql.new_workspace()
        self._ws_ac = facl.new_ac_workspace(self.rule_base.n_rules, heading_sets)
        self._no_trajectory = np.zeros((0, len(TRAJECTORY_COLUMNS)))

    def play(
        self,
        invader_fql: bool,
        invader_start: Pose,
        guard_start: Pose,
        fql_player: tuple[np.ndarray, fql.StepFactors, np.random.Generator],
        ac_player: tuple[np.ndarray, np.ndarray, facl.ACFactors, np.random.Generator],
        frame: int = FRAME_RELATIVE,
    ) -> tuple[int, int, float]:
        """One game: ``(outcome code, steps, payoff [units])``.

        ``fql_player``: the FQL side's table, greedy factors and generator; ``ac_player``: the
        actor-critic side's actor, critic, greedy factors and generator; ``frame``: the
        guard's heading frame.
        """
        q, f_q, rng_q = fql_player
        actor, critic, f_ac, rng_ac = ac_player
        if actor.shape != (self.rule_base.n_rules,) or critic.size != self._ws_ac.trace_v.size:
            raise ValueError(
                f"actor-critic tables: shapes {actor.shape}, {critic.shape} do not fit "
                "this player's workspace"
            )
        code, steps, value = play_mixed_pair_compiled(
            self._p, bool(invader_fql), int(frame), pose_array(invader_start, guard_start),
            self.rule_base, q, fql_floats(f_q), rng_q, self._ws_q, actor, critic,
            ac_floats(f_ac), rng_ac, self._ws_ac, self._no_trajectory,
        )  # fmt: skip
        return int(code), int(steps), float(value)


class PairGames:
    """Plays learning-guard games through the compiled pair kernels, reusing workspaces.

    ``learner`` is ``fql`` or ``facl`` (both sides' learner when the invader learns);
    ``heading_sets`` sizes the actor-critic critics (guard, invader). Not thread-safe.
    """

    def __init__(
        self,
        learner: str,
        heading_sets: tuple[int, int] = (8, 8),
        config: GameConfig | None = None,
        rule_base: RuleBase | None = None,
    ) -> None:
        self.learner = learner
        self.config = config or GameConfig()
        self.rule_base = rule_base or default_rule_base()
        self._p = self.config.kernel()
        n = self.rule_base.n_rules
        self._no_trajectory = np.zeros((0, len(TRAJECTORY_COLUMNS)))
        self._trajectory = np.zeros((self._p.max_steps + 1, len(TRAJECTORY_COLUMNS)))
        self._unused_rng = np.random.default_rng(0)
        if learner == "fql":
            self._ws_g, self._ws_i = fql.new_workspace(), fql.new_workspace()
            self._unused = (np.zeros((n, self.rule_base.n_actions)),)
        else:
            self._ws_g = facl.new_ac_workspace(n, heading_sets[0])
            self._ws_i = facl.new_ac_workspace(n, heading_sets[1])
            self._unused = (np.zeros(n), np.zeros((n, heading_sets[1])))

    def play(
        self,
        invader: int,
        invader_start: Pose,
        guard_start: Pose,
        guard_tables: tuple[np.ndarray, ...],
        guard_factors: fql.StepFactors | facl.ACFactors,
        guard_rng: np.random.Generator,
        invader_tables: tuple[np.ndarray, ...] | None = None,
        invader_factors: fql.StepFactors | facl.ACFactors | None = None,
        invader_rng: np.random.Generator | None = None,
        frame: int = FRAME_RELATIVE,
        record: bool = False,
    ) -> tuple[int, int, float, GameRecord | None]:
        """One game: ``(outcome code, steps, payoff [units], GameRecord or None)``.

        ``invader`` is a fixed invader's code or :data:`LEARNING_INVADER` (then
        ``invader_tables``, ``invader_factors`` and ``invader_rng`` are needed); ``frame`` is
        the guard's action frame, a code of :data:`learning.guard.FRAMES`. Tables are updated
        in place by a side whose factors have a step size.
        """
        if invader == LEARNING_INVADER and (
            invader_tables is None or invader_factors is None or invader_rng is None
        ):
            raise ValueError("the learning invader needs its tables, factors and generator")
        tables_i = invader_tables if invader_tables is not None else self._unused
        rng_i = invader_rng if invader_rng is not None else self._unused_rng
        trajectory = self._trajectory if record else self._no_trajectory
        start = pose_array(invader_start, guard_start)
        if self.learner == "fql":
            f_i = invader_factors or fql.StepFactors(0.0, 0.0, 0.0, 0.0, 0.0, 0)
            code, steps, value = play_fql_pair_compiled(
                self._p, int(invader), int(frame), start, self.rule_base,
                tables_i[0], fql_floats(f_i), rng_i, self._ws_i,
                guard_tables[0], fql_floats(guard_factors), guard_rng, self._ws_g, trajectory,
            )  # fmt: skip
        else:
            self._check_ac(guard_tables, self._ws_g, "guard")
            if invader == LEARNING_INVADER:
                self._check_ac(tables_i, self._ws_i, "invader")
            f_i = invader_factors or facl.ACFactors(0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1, 0, 0)
            code, steps, value = play_facl_pair_compiled(
                self._p, int(invader), int(frame), start, self.rule_base,
                tables_i[0], tables_i[1], ac_floats(f_i), rng_i, self._ws_i,
                guard_tables[0], guard_tables[1], ac_floats(guard_factors), guard_rng,
                self._ws_g, trajectory,
            )  # fmt: skip
        rec = (
            record_from_buffer(self._trajectory, code, steps, value, self._p.dt) if record else None
        )
        return int(code), int(steps), float(value), rec

    def _check_ac(self, tables, ws: facl.ACWorkspace, side: str) -> None:
        # Compiled code does not check bounds: the traces must fit the critic exactly.
        actor, critic = tables
        if actor.shape != (self.rule_base.n_rules,) or critic.size != ws.trace_v.size:
            raise ValueError(
                f"{side} actor-critic tables: shapes {actor.shape}, {critic.shape} do not fit "
                f"this player's workspace"
            )
