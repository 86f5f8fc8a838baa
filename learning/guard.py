"""The learning guard: FQL and the actor-critic from the guard's side (docs/rules.md §7).

The guard sees ``(theta_G, e1, e2)`` (:func:`sim.core.inputs.guard_inputs`: its bearing to the
territory and the invader's offset from it), fuzzified by the same partitions and 225 rules
as the invader's inputs; the actor-critic guard's angle input may look at ``P*`` or ``M*``
instead (``FACLConfig.inputs``, :func:`sim.core.inputs.guard_aimed_inputs`). Its action, or
the actor's continuous output, is a heading **relative to its bearing to the invader**
(``frame="relative"``, 0 = straight at the invader), so a zero actor is the irrational guard;
``frame="global"`` reads it as a global heading, ``frame="radius-aware"`` relative to its
bearing to ``M*``. It is paid :func:`sim.core.inputs.guard_reward` and maximises the payoff.

The learners' own step functions do the work: FQL's guard inputs are the invader's with the
players exchanged, so :func:`learning.fql.fql_act` is called with the guard's position where
the invader's goes, and the actor-critic guard decides through
:func:`learning.facl.decide_on` on its own inputs. Every piece is ``register_jitable``: the
compiled loops (:mod:`learning.kernels.guard`) and the per-step :class:`FQLGuard` /
:class:`ACGuard` run the same code.
"""

from __future__ import annotations

import numpy as np

from learning.facl import (
    SLOT_HEADING,
    ACFactors,
    after_step,
    decide_on,
    is_learning,
    new_ac_workspace,
    reset_ac_workspace,
)
from learning.fql import (
    DRAW_BLOCK,
    DRAWS_PER_STEP,
    StepFactors,
    fql_act,
    fql_learn,
    top_up,
    workspace_buffers,
    workspace_views,
)
from learning.fuzzy import RuleBase
from sim.core.config import GameConfig, KernelParams
from sim.core.geometry import AIM_RADIUS_AWARE, aim_point, heading_to
from sim.core.inputs import guard_aimed_inputs, position_reward
from sim.core.kinematics import steer
from sim.core.policies import GameState
from sim.util.jit import register_jitable
from sim.util.validate import check_choice

FRAME_GLOBAL, FRAME_RELATIVE, FRAME_RADIUS_AWARE = 0, 1, 2
"""Codes of :data:`FRAMES`."""
FRAMES: dict[str, int] = {
    "relative": FRAME_RELATIVE,
    "global": FRAME_GLOBAL,
    "radius-aware": FRAME_RADIUS_AWARE,
}
"""How a guard's action is read: relative to its bearing to the invader (a zero actor is the
irrational guard), a global heading, or relative to its bearing to ``M*`` of the pair (a zero
actor is the ``optimal-r`` guard: an analytic prior)."""
ROLES = ("invader", "guard")
"""The sides a table file can play."""


def check_frame(frame: str) -> int:
    """The code of ``frame``; a :class:`~sim.util.validate.ConfigError` for a bad name."""
    check_choice("frame", frame, FRAMES)
    return FRAMES[frame]


@register_jitable
def frame_offset(frame: int, ix: float, iy: float, gx: float, gy: float, p: KernelParams) -> float:
    """The angle [rad] a guard's action is added to, by ``frame``.

    Its bearing to the invader, 0, or its bearing to ``M*`` of the invader at ``(ix, iy)``
    against it (with ``p``'s speeds and capture radius).
    """
    if frame == FRAME_RELATIVE:
        return heading_to(gx, gy, ix, iy)
    if frame == FRAME_RADIUS_AWARE:
        mx, my = aim_point(AIM_RADIUS_AWARE, ix, iy, gx, gy, p)
        return heading_to(gx, gy, mx, my)
    return 0.0


@register_jitable
def guard_fql_act(
    q: np.ndarray,
    rb: RuleBase,
    f: StepFactors,
    ix: float,
    iy: float,
    gx: float,
    gy: float,
    p: KernelParams,
    ws,
    fired: int,
    frame: int,
) -> tuple[int, float, float]:
    """The FQL guard's step: ``(n firing, desired global heading [rad], Q(x_t))``.

    :func:`learning.fql.fql_act` on the guard's inputs (the players exchanged); the action
    is then turned from the guard's frame into a global heading.
    """
    n, u, q_taken = fql_act(q, rb, f, gx, gy, ix, iy, p, ws, fired)
    return n, u + frame_offset(frame, ix, iy, gx, gy, p), q_taken


@register_jitable
def guard_decide(
    actor: np.ndarray,
    critic: np.ndarray,
    rb: RuleBase,
    f: ACFactors,
    ix: float,
    iy: float,
    gx: float,
    gy: float,
    gphi: float,
    p: KernelParams,
    ws,
    rng,
    learning: bool,
) -> float:
    """A new actor-critic decision of the guard: the held relative heading ``U'`` [rad].

    :func:`learning.facl.decide_on` on the guard's inputs (``f.inputs``: the point its angle
    input looks at, :func:`sim.core.inputs.guard_aimed_inputs`), its critic reading the
    guard's own heading ``gphi``; the caller steers to ``guard_heading_now`` every step.
    """
    theta, e1, e2 = guard_aimed_inputs(f.inputs, ix, iy, gx, gy, p, rb.d_centres[-1])
    return decide_on(actor, critic, rb, f, theta, e1, e2, gphi, ws, rng, learning)


@register_jitable
def guard_heading_now(
    ws, frame: int, ix: float, iy: float, gx: float, gy: float, p: KernelParams
) -> float:
    """The actor-critic guard's desired global heading [rad]: the held action in its frame.

    The frame moves with the invader between decisions, so a zero actor chases every step.
    """
    return ws.state[SLOT_HEADING] + frame_offset(frame, ix, iy, gx, gy, p)


class FQLGuard:
    """The FQL guard as a per-step policy for :func:`sim.core.game.play_game` (plain Python).

    Learns in :meth:`observe` when ``factors.alpha > 0`` (``q`` updated in place); every
    random number comes from ``rng``. The readable form of the compiled loop.
    """

    name = "fql-guard"

    def __init__(
        self,
        q: np.ndarray,
        rule_base: RuleBase,
        factors: StepFactors,
        config: GameConfig,
        rng: np.random.Generator,
        frame: str = "relative",
    ) -> None:
        if q.shape != (rule_base.n_rules, rule_base.n_actions):
            raise ValueError(f"qtable: shape {q.shape} does not fit the rule base")
        self.q, self.rule_base, self.factors, self.rng = q, rule_base, factors, rng
        self._frame = check_frame(frame)
        self._ws = workspace_views(*workspace_buffers())
        self._p = config.kernel()
        self._n = 0
        self._q_taken = 0.0

    def reset(self) -> None:
        self._ws.cursor[0] = DRAW_BLOCK
        self._n = 0

    def command(self, state: GameState) -> float:
        i, g = state
        if DRAW_BLOCK - self._ws.cursor[0] < DRAWS_PER_STEP:
            top_up(self.rng, self._ws)
        p = self._p
        self._n, heading, self._q_taken = guard_fql_act(
            self.q, self.rule_base, self.factors, i.x, i.y, g.x, g.y, p, self._ws, -1,
            self._frame,
        )  # fmt: skip
        return steer(heading, g.phi, p.max_turn_rate, p.dt)

    def observe(self, state: GameState, next_state: GameState, done: bool) -> None:
        if self.factors.alpha == 0.0:
            return
        (i0, g0), (i1, g1) = state, next_state
        p, f = self._p, self.factors
        r = -position_reward(
            i0.x, i0.y, g0.x, g0.y, i1.x, i1.y, g1.x, g1.y, p.territory_x, p.territory_y,
            f.reward_k, f.reward_j,
        )  # fmt: skip
        fql_learn(  # on the guard's inputs: the players exchanged
            self.q, self.rule_base, f, self._ws, self._n, self._q_taken, r,
            g1.x, g1.y, i1.x, i1.y, done, p,
        )  # fmt: skip


class ACGuard:
    """The actor-critic guard as a per-step policy for :func:`sim.core.game.play_game` (Python).

    Learns when ``factors`` has a step size (``actor``, ``critic`` updated in place); its
    exploration draws from ``rng``.
    """

    name = "facl-guard"

    def __init__(
        self,
        actor: np.ndarray,
        critic: np.ndarray,
        rule_base: RuleBase,
        factors: ACFactors,
        config: GameConfig,
        rng: np.random.Generator,
        frame: str = "relative",
    ) -> None:
        if actor.shape != (rule_base.n_rules,) or critic.shape[:1] != (rule_base.n_rules,):
            raise ValueError(f"actor-critic tables: shapes {actor.shape}, {critic.shape}")
        self.actor, self.critic, self.rule_base = actor, critic, rule_base
        self.factors, self.rng = factors, rng
        self._frame = check_frame(frame)
        self._p = config.kernel()
        self._ws = new_ac_workspace(rule_base.n_rules, critic.shape[1])
        self._learning = bool(is_learning(factors))
        self._step = 0

    def reset(self) -> None:
        reset_ac_workspace(self._ws)
        self._step = 0

    def command(self, state: GameState) -> float:
        i, g = state
        f, p = self.factors, self._p
        if self._step % f.hold == 0:
            guard_decide(
                self.actor, self.critic, self.rule_base, f, i.x, i.y, g.x, g.y, g.phi, p,
                self._ws, self.rng, self._learning,
            )  # fmt: skip
        self._step += 1
        heading = guard_heading_now(self._ws, self._frame, i.x, i.y, g.x, g.y, p)
        return steer(heading, g.phi, p.max_turn_rate, p.dt)

    def observe(self, state: GameState, next_state: GameState, done: bool) -> None:
        if not self._learning:
            return
        (i0, g0), (i1, g1) = state, next_state
        after_step(
            self.actor, self.critic, self.factors, self._ws, -1.0,
            i0.x, i0.y, g0.x, g0.y, i1.x, i1.y, g1.x, g1.y, done, self._p,
        )  # fmt: skip
