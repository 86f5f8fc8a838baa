"""Fuzzy actor-critic learning (FACL): a continuous heading per rule, a critic, held decisions.

Beside the paper's FQL (:mod:`learning.fql`), over the same fuzzy state (docs/rules.md §3):

- the **actor** holds one continuous desired heading ``a_l`` [rad] per rule; the output is
  ``U = sum phi_l a_l`` over the firing rules, explored as ``U' = U + sigma N(0, 1)``;
- the **critic** values the state: ``V = sum_l sum_h phi_l mu_h(phi_I) v[l, h]``, where
  ``mu_h`` is a circular partition of the invader's own heading into ``heading_sets`` sets
  (1: a critic blind to the heading). The heading matters to the value because turning takes
  time: an invader facing away from the territory is worth less than one facing it;
- a **decision** is held for ``hold`` control steps (a semi-Markov step): the eq. (12) reward
  is summed over those steps and the temporal difference is taken once per decision,
  ``delta = R + gamma V(x') - V(x)`` (``V = 0`` once the game ended), with a discount
  ``gamma`` per decision that does not decay;
- accumulating eligibility traces ``e <- gamma lambda e + grad`` carry ``delta`` back over
  earlier decisions: ``v += critic_rate delta e_v``, ``a += actor_rate delta e_a`` with
  ``e_a[l] += phi_l (U' - U)``.

Every piece is ``register_jitable``: the compiled game loop (:mod:`learning.kernels.pair`) and the
per-step :class:`ACInvader` policy (physics robots, ``territory play``) run the same code.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import ClassVar, NamedTuple

import numpy as np

from learning.fql import DEFUZZ, ExponentialDecay, defuzzify
from learning.fuzzy import MAX_FIRING, RuleBase, fire_rules
from sim.core.config import GameConfig, KernelParams
from sim.core.inputs import INPUT_KINDS, aimed_inputs, position_reward
from sim.core.kinematics import steer
from sim.core.policies import GameState
from sim.util import jit
from sim.util.jit import register_jitable
from sim.util.validate import check_choice, check_int, check_number

INITS = ("territory", "zero")
"""Initial actor: every rule heading at its angle set's line of sight to the territory, or 0."""
MAX_HOLD = 1000
"""Most control steps a decision may be held [-]."""
MAX_HEADING_SETS = 64
"""Most sets in the critic's partition of the invader's heading [-]."""

# Slots of the workspace's float state (ACWorkspace.state), shared with the guard's and the
# team's actor-critic steps.
SLOT_VALUE = 0
"""V(x) of the pending decision."""
SLOT_REWARD = 1
"""Reward summed since that decision."""
SLOT_PENDING = 2
"""1.0 while a decision awaits its temporal difference."""
SLOT_HEADING = 3
"""The held desired heading U' [rad]."""


class ACFactors(NamedTuple):
    """The step sizes, exploration and constants in force during one game."""

    actor_rate: float
    """Actor step size [-]; 0 with ``critic_rate`` 0 means no learning."""
    critic_rate: float
    """Critic step size [-]."""
    sigma: float
    """Standard deviation of the exploration around the actor's heading [rad]."""
    gamma: float
    """Discount per decision [-]."""
    lam: float
    """Eligibility-trace decay lambda [-]."""
    reward_k: float
    """K of eq. (12) [-]."""
    reward_j: float
    """J of eq. (12) [-]."""
    hold: int
    """Control steps each decision is held [-]."""
    inputs: int
    """A code of :data:`sim.core.inputs.INPUT_KINDS`: what the angle input looks at."""
    defuzz: int
    """:data:`learning.fql.ARITHMETIC` (``U = sum phi_l a_l``) or :data:`learning.fql.CIRCULAR`."""


@dataclass(frozen=True)
class ACSchedule(ExponentialDecay):
    """Exponential decay of step sizes and exploration over epochs (or games) ``j``.

    :meth:`at` gives ``(actor_rate, critic_rate, sigma)``.
    """

    DECAYS: ClassVar[tuple[tuple[str, str, float], ...]] = (
        ("actor_rate0", "actor_decay", 1.0),
        ("critic_rate0", "critic_decay", 1.0),
        ("sigma0", "sigma_decay", math.pi),
    )

    actor_rate0: float = 0.04
    """Initial actor step size [-]."""
    actor_decay: float = 0.995
    """Per-epoch decay of the actor step size, in (0, 1] [-]."""
    critic_rate0: float = 0.5
    """Initial critic step size [-]."""
    critic_decay: float = 0.995
    """Per-epoch decay of the critic step size, in (0, 1] [-]."""
    sigma0: float = 0.6
    """Initial exploration standard deviation [rad]."""
    sigma_decay: float = 0.995
    """Per-epoch decay of the exploration, in (0, 1] [-]."""


@dataclass(frozen=True)
class FACLConfig:
    """The actor-critic learner: schedule, decisions, traces, critic inputs, reward weights."""

    schedule: ACSchedule = ACSchedule()
    """Step-size and exploration decay."""
    gamma: float = 0.9
    """Discount per decision [-] (not decayed)."""
    lam: float = 0.9
    """Eligibility-trace decay [-]."""
    hold: int = 50
    """Control steps each decision is held [-] (50 = 0.5 s)."""
    heading_sets: int = 8
    """Sets of the critic's circular partition of the invader's heading (1: blind to it)."""
    init: str = "territory"
    """Initial actor: ``territory`` (towards it) or ``zero``."""
    reward_k: float = 2.0
    """K of eq. (12) [-]."""
    reward_j: float = 1.0
    """J of eq. (12) [-]."""
    inputs: str = "territory"
    """What the angle input looks at: ``territory`` (the paper's line of sight to T),
    ``interception`` (to ``P*``) or ``radius-aware`` (to ``M*``); see
    :data:`sim.core.inputs.INPUT_KINDS`."""
    defuzz: str = "arithmetic"
    """The actor's output: ``arithmetic``, ``U = sum phi_l a_l``, or ``circular``, the heading of
    ``sum phi_l (cos a_l, sin a_l)``: a rule's heading then counts modulo ``2 pi``."""

    def __post_init__(self) -> None:
        check_choice("inputs", self.inputs, INPUT_KINDS)
        check_choice("defuzz", self.defuzz, DEFUZZ)
        check_number("gamma", self.gamma, 0.0, 1.0)
        check_number("lam", self.lam, 0.0, 1.0)
        check_int("hold", self.hold, 1, MAX_HOLD)
        check_int("heading_sets", self.heading_sets, 1, MAX_HEADING_SETS)
        check_choice("init", self.init, INITS)
        for name in ("reward_k", "reward_j"):
            check_number(name, getattr(self, name), 0.0)

    def factors(self, j: int) -> ACFactors:
        """Factors of training game ``j``."""
        actor, critic, sigma = self.schedule.at(j)
        return ACFactors(
            actor, critic, sigma, self.gamma, self.lam, self.reward_k, self.reward_j, self.hold,
            INPUT_KINDS.index(self.inputs), DEFUZZ[self.defuzz],
        )  # fmt: skip

    def greedy(self) -> ACFactors:
        """Factors of a test game: no learning, no exploring, the same held decisions."""
        return ACFactors(
            0.0, 0.0, 0.0, self.gamma, self.lam, self.reward_k, self.reward_j, self.hold,
            INPUT_KINDS.index(self.inputs), DEFUZZ[self.defuzz],
        )  # fmt: skip

    def new_tables(self, rb: RuleBase) -> tuple[np.ndarray, np.ndarray]:
        """A fresh ``(actor [rad], critic)``: the actor from :attr:`init`, the critic zero."""
        actor = np.zeros(rb.n_rules)
        if self.init == "territory":
            nd = len(rb.d_centres)
            actor[:] = np.repeat(rb.theta_centres, nd * nd)
        return actor, np.zeros((rb.n_rules, self.heading_sets))


class ACWorkspace(NamedTuple):
    """Scratch arrays and the running state of one actor-critic game (no allocation)."""

    idx: np.ndarray
    """Firing rules of the last decision, ``int64[8]``."""
    w: np.ndarray
    """Their normalised strengths, ``float64[8]``."""
    hidx: np.ndarray
    """Heading sets of the last decision, ``int64[2]``."""
    hw: np.ndarray
    """Their memberships, ``float64[2]``."""
    trace_v: np.ndarray
    """Critic traces, flat ``float64[n_rules * heading_sets]``."""
    trace_a: np.ndarray
    """Actor traces, ``float64[n_rules]``."""
    state: np.ndarray
    """``float64[4]``: V of the pending decision, reward since, pending flag, held heading."""


def new_ac_workspace(n_rules: int, heading_sets: int) -> ACWorkspace:
    """A workspace for tables of ``n_rules`` rules and ``heading_sets`` heading sets."""
    return ACWorkspace(
        np.zeros(MAX_FIRING, dtype=np.int64),
        np.zeros(MAX_FIRING),
        np.zeros(2, dtype=np.int64),
        np.zeros(2),
        np.zeros(n_rules * heading_sets),
        np.zeros(n_rules),
        np.zeros(4),
    )


@register_jitable
def reset_ac_workspace(ws: ACWorkspace) -> None:
    """Forget the traces and any pending decision (the start of a game)."""
    ws.trace_v[:] = 0.0
    ws.trace_a[:] = 0.0
    ws.state[:] = 0.0


@register_jitable
def heading_memberships(phi: float, n_sets: int, hidx: np.ndarray, hw: np.ndarray) -> int:
    """Memberships of heading ``phi`` [rad] in ``n_sets`` circular triangular sets; their count.

    Set ``h`` is centred on ``2 pi h / n_sets``; at most two sets fire. One set is the blind
    critic: membership 1.
    """
    if n_sets == 1:
        hidx[0] = 0
        hw[0] = 1.0
        return 1
    two_pi = 2.0 * math.pi
    x = phi - two_pi * math.floor(phi / two_pi)
    pos = x * n_sets / two_pi
    k = math.floor(pos)
    frac = pos - k
    k = k % n_sets
    hidx[0] = k
    hw[0] = 1.0 - frac
    hidx[1] = (k + 1) % n_sets
    hw[1] = frac
    return 2


@register_jitable
def critic_value(critic: np.ndarray, ws: ACWorkspace, n: int, m: int) -> float:
    """``V(x) = sum_k sum_h w_k mu_h v[l_k, h]`` over the firing rules and heading sets."""
    total = 0.0
    for k in range(n):
        row = ws.idx[k]
        for h in range(m):
            total += ws.w[k] * ws.hw[h] * critic[row, ws.hidx[h]]
    return total


@register_jitable
def temporal_difference(
    actor: np.ndarray, critic: np.ndarray, f: ACFactors, ws: ACWorkspace, v_next: float
) -> None:
    """Settle the pending decision: ``delta = R + gamma v_next - V(x)``; update along the traces."""
    delta = ws.state[SLOT_REWARD] + f.gamma * v_next - ws.state[SLOT_VALUE]
    step_v = f.critic_rate * delta
    step_a = f.actor_rate * delta
    heading_sets = critic.shape[1]
    for l in range(actor.shape[0]):  # noqa: E741 (the rule index of the docs)
        actor[l] += step_a * ws.trace_a[l]
        base = l * heading_sets
        for h in range(heading_sets):
            critic[l, h] += step_v * ws.trace_v[base + h]
    ws.state[SLOT_PENDING] = 0.0


@register_jitable
def decide(
    actor: np.ndarray,
    critic: np.ndarray,
    rb: RuleBase,
    f: ACFactors,
    ix: float,
    iy: float,
    iphi: float,
    gx: float,
    gy: float,
    p: KernelParams,
    ws: ACWorkspace,
    rng,
    learning: bool,
) -> float:
    """A new decision at ``(ix, iy, iphi)``, ``(gx, gy)``: returns the held heading ``U'`` [rad].

    When learning, first settles the pending decision with ``V`` of this state, then decays
    the traces and adds this decision's. Draws one normal from ``rng`` when ``f.sigma > 0``.
    """
    theta, d1, d2 = aimed_inputs(f.inputs, ix, iy, gx, gy, p, rb.d_centres[-1])
    return decide_on(actor, critic, rb, f, theta, d1, d2, iphi, ws, rng, learning)


@register_jitable
def decide_on(
    actor: np.ndarray,
    critic: np.ndarray,
    rb: RuleBase,
    f: ACFactors,
    theta: float,
    d1: float,
    d2: float,
    iphi: float,
    ws: ACWorkspace,
    rng,
    learning: bool,
) -> float:
    """:func:`decide` on given inputs ``(theta [rad], d1 [units], d2 [units])``.

    ``iphi`` [rad] is the deciding player's heading, which the critic reads; a player whose
    inputs are not the invader's (the learning guard) computes them itself.
    """
    n = fire_rules(theta, d1, d2, rb, ws.idx, ws.w)
    heading = defuzzify(ws.w, ws.idx, n, actor, f.defuzz)
    explore = f.sigma * rng.standard_normal() if f.sigma > 0.0 else 0.0
    if learning:
        heading_sets = critic.shape[1]
        m = heading_memberships(iphi, heading_sets, ws.hidx, ws.hw)
        if ws.state[SLOT_PENDING] != 0.0:
            temporal_difference(actor, critic, f, ws, critic_value(critic, ws, n, m))
            # The actor moved: this decision's heading is the updated actor's.
            heading = defuzzify(ws.w, ws.idx, n, actor, f.defuzz)
        decay = f.gamma * f.lam
        for i in range(ws.trace_v.shape[0]):
            ws.trace_v[i] *= decay
        for i in range(ws.trace_a.shape[0]):
            ws.trace_a[i] *= decay
        for k in range(n):
            row = ws.idx[k]
            ws.trace_a[row] += ws.w[k] * explore
            for h in range(m):
                ws.trace_v[row * heading_sets + ws.hidx[h]] += ws.w[k] * ws.hw[h]
        ws.state[SLOT_VALUE] = critic_value(critic, ws, n, m)
        ws.state[SLOT_REWARD] = 0.0
        ws.state[SLOT_PENDING] = 1.0
    ws.state[SLOT_HEADING] = heading + explore
    return heading + explore


@register_jitable
def after_step(
    actor: np.ndarray,
    critic: np.ndarray,
    f: ACFactors,
    ws: ACWorkspace,
    sign: float,
    ix0: float,
    iy0: float,
    gx0: float,
    gy0: float,
    ix1: float,
    iy1: float,
    gx1: float,
    gy1: float,
    done: bool,
    p: KernelParams,
) -> None:
    """Add one step's reward to the pending decision; settle it when the game ended.

    ``sign`` 1 pays the invader's eq. (12) reward, -1 the guard's (its negation, docs/rules.md
    §7), so one learner serves both sides.
    """
    ws.state[SLOT_REWARD] += sign * position_reward(
        ix0, iy0, gx0, gy0, ix1, iy1, gx1, gy1, p.territory_x, p.territory_y, f.reward_k, f.reward_j
    )
    if done and ws.state[SLOT_PENDING] != 0.0:
        temporal_difference(actor, critic, f, ws, 0.0)


@register_jitable
def is_learning(f: ACFactors) -> bool:
    """Whether these factors change the tables."""
    return f.actor_rate > 0.0 or f.critic_rate > 0.0


decide_compiled = jit.compiled(decide)
after_step_compiled = jit.compiled(after_step)


def check_ac_tables(actor: np.ndarray, critic: np.ndarray, rule_base: RuleBase) -> None:
    """Refuse an actor and a critic that are not one heading and one row of values per rule."""
    if actor.shape != (rule_base.n_rules,) or critic.shape[:1] != (rule_base.n_rules,):
        raise ValueError(
            f"actor-critic tables: expected ({rule_base.n_rules},) and "
            f"({rule_base.n_rules}, sets), got {actor.shape} and {critic.shape}"
        )


class ACPolicy:
    """What every actor-critic invader policy holds: its tables, factors, generator, constants.

    ``actor`` and ``critic`` are updated in place when ``factors`` has a step size; the
    exploration draws from ``rng``; the kernel constants come from ``config``.

    ``compiled=False`` runs the plain Python form of the same functions (the equivalence
    test's reference). A subclass builds its workspaces in :meth:`_setup`.
    """

    name = "facl"

    def __init__(
        self,
        actor: np.ndarray,
        critic: np.ndarray,
        rule_base: RuleBase,
        factors: ACFactors,
        config: GameConfig,
        rng: np.random.Generator,
        compiled: bool = True,
    ) -> None:
        check_ac_tables(actor, critic, rule_base)
        self.actor, self.critic, self.rule_base = actor, critic, rule_base
        self.factors, self.rng = factors, rng
        self._p = config.kernel()
        self._setup(compiled)

    def _setup(self, compiled: bool) -> None:
        raise NotImplementedError


class ACInvader(ACPolicy):
    """The actor-critic invader as a per-step policy for :func:`sim.core.game.play_game`."""

    def _setup(self, compiled: bool) -> None:
        factors, rule_base, critic = self.factors, self.rule_base, self.critic
        self._ws = new_ac_workspace(rule_base.n_rules, critic.shape[1])
        self._learning = bool(is_learning(factors))
        self._decide = decide_compiled.dispatcher if compiled else decide
        self._after = after_step_compiled.dispatcher if compiled else after_step
        self._step = 0

    def reset(self) -> None:
        reset_ac_workspace(self._ws)
        self._step = 0

    def command(self, state: GameState) -> float:
        i, g = state
        f, p = self.factors, self._p
        if self._step % f.hold == 0:
            self._decide(
                self.actor, self.critic, self.rule_base, f, i.x, i.y, i.phi, g.x, g.y, p,
                self._ws, self.rng, self._learning,
            )  # fmt: skip
        self._step += 1
        return steer(self._ws.state[SLOT_HEADING], i.phi, p.max_turn_rate, p.dt)

    def observe(self, state: GameState, next_state: GameState, done: bool) -> None:
        if not self._learning:
            return
        (i0, g0), (i1, g1) = state, next_state
        self._after(
            self.actor, self.critic, self.factors, self._ws, 1.0,
            i0.x, i0.y, g0.x, g0.y, i1.x, i1.y, g1.x, g1.y, done, self._p,
        )  # fmt: skip
