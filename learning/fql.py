"""Fuzzy Q-learning (paper eqs. 4-9, 12, 13; Algorithm 1; docs/rules.md §3).

One control step is :func:`fql_act` (fuzzify, pick an action per firing rule, defuzzify the
heading, value the choice) followed, once the world has moved, by :func:`fql_learn` (reward,
greedy value of the new state, temporal difference, update of the firing rules). Both are
``register_jitable``: the compiled game loop and the per-step :class:`FQLInvader` policy run
the same code, plain or compiled.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import ClassVar, NamedTuple

import numpy as np

from learning.fuzzy import MAX_FIRING, RuleBase, fire_rules
from sim.core.config import GameConfig, KernelParams, kernel_params_from
from sim.core.inputs import position_reward, state_inputs
from sim.core.kinematics import steer
from sim.core.policies import GameState
from sim.util import jit
from sim.util.jit import register_jitable
from sim.util.validate import check_choice, check_number

ARITHMETIC = 0
CIRCULAR = 1
DEFUZZ: dict[str, int] = {"arithmetic": ARITHMETIC, "circular": CIRCULAR}
"""Defuzzification modes: the paper's weighted arithmetic mean (eq. 4) or the circular mean."""


class StepFactors(NamedTuple):
    """The learning factors and reward weights in force during one game."""

    alpha: float
    """Learning rate [-] (eq. 9); 0 means no learning."""
    gamma: float
    """Discount ("forgetting") factor [-] (eq. 8)."""
    epsilon: float
    """Exploration probability per firing rule [-]."""
    reward_k: float
    """Weight K of getting closer to the territory [-] (eq. 12)."""
    reward_j: float
    """Weight J of letting the guard close in [-] (eq. 12)."""
    defuzz: int
    """:data:`ARITHMETIC` or :data:`CIRCULAR`."""


class ExponentialDecay:
    """Factors that decay exponentially over epochs ``j``: ``x_j = x0 * decay**j`` (eq. 13).

    A frozen dataclass built on it lists its factors in :attr:`DECAYS`, each as the name of
    its initial value, the name of its per-epoch decay (in (0, 1]) and the initial value's
    upper bound; :meth:`at` gives them in that order.
    """

    DECAYS: ClassVar[tuple[tuple[str, str, float], ...]] = ()

    def __post_init__(self) -> None:
        for start, _, high in self.DECAYS:
            check_number(start, getattr(self, start), 0.0, high)
        for _, decay, _ in self.DECAYS:
            check_number(decay, getattr(self, decay), 0.0, 1.0, low_open=True)

    def at(self, j: int) -> tuple[float, ...]:
        """The factors at epoch (or game) ``j = 0, 1, ...``, in :attr:`DECAYS`' order."""
        return tuple(
            getattr(self, start) * getattr(self, decay) ** j for start, decay, _ in self.DECAYS
        )


@dataclass(frozen=True)
class LearningSchedule(ExponentialDecay):
    """Exponential decay of the learning factors over epochs ``j`` (paper eq. 13)."""

    DECAYS: ClassVar[tuple[tuple[str, str, float], ...]] = (
        ("alpha0", "alpha_decay", 1.0),
        ("gamma0", "gamma_decay", 1.0),
        ("epsilon0", "epsilon_decay", 1.0),
    )

    alpha0: float = 0.1
    """Initial learning rate [-]."""
    alpha_decay: float = 0.99
    """Per-epoch decay of the learning rate, in (0, 1] [-]."""
    gamma0: float = 0.9
    """Initial discount factor [-]."""
    gamma_decay: float = 0.92
    """Per-epoch decay of the discount factor, in (0, 1] [-]."""
    epsilon0: float = 0.3
    """Initial exploration rate [-]."""
    epsilon_decay: float = 0.95
    """Per-epoch decay of the exploration rate, in (0, 1] [-]."""


@dataclass(frozen=True)
class FQLConfig:
    """The learner: schedule, reward weights and defuzzification (paper 4-6)."""

    schedule: LearningSchedule = LearningSchedule()
    """Learning-factor decay (eq. 13)."""
    reward_k: float = 2.0
    """K of eq. (12) [-]."""
    reward_j: float = 1.0
    """J of eq. (12) [-]."""
    defuzz: str = "arithmetic"
    """``arithmetic`` (paper eq. 4) or ``circular``."""

    def __post_init__(self) -> None:
        check_choice("defuzz", self.defuzz, DEFUZZ)
        for name in ("reward_k", "reward_j"):
            check_number(name, getattr(self, name), 0.0)

    def factors(self, j: int) -> StepFactors:
        """Learning factors for training game ``j``."""
        alpha, gamma, epsilon = self.schedule.at(j)
        return StepFactors(alpha, gamma, epsilon, self.reward_k, self.reward_j, DEFUZZ[self.defuzz])

    def greedy(self) -> StepFactors:
        """Factors of a test game: ``alpha = gamma = epsilon = 0`` (no learning, no exploring)."""
        return StepFactors(0.0, 0.0, 0.0, self.reward_k, self.reward_j, DEFUZZ[self.defuzz])


DRAW_BLOCK = 1024
"""Uniform draws fetched from the generator at a time (see :func:`top_up`)."""
DRAWS_PER_STEP = 2 * MAX_FIRING
"""Most uniforms one control step can use: an exploration test and an action per rule."""


class Workspace(NamedTuple):
    """Scratch arrays of one learner's control step (compiled code does not allocate)."""

    idx: np.ndarray
    """Indices of this state's firing rules, ``int64[8]``."""
    w: np.ndarray
    """Their normalised firing strengths, ``float64[8]``."""
    act: np.ndarray
    """The action index chosen for each, ``int64[8]``."""
    idx_next: np.ndarray
    """Firing rules of the next state, ``int64[8]``."""
    w_next: np.ndarray
    """Their strengths, ``float64[8]``."""
    draws: np.ndarray
    """Buffered uniforms from the generator, ``float64[DRAW_BLOCK]``."""
    cursor: np.ndarray
    """``int64[1]``: index of the next unused uniform (``DRAW_BLOCK`` when empty)."""


def new_workspace() -> Workspace:
    """A fresh workspace with no buffered uniforms (views of :func:`workspace_buffers`)."""
    return workspace_views(*workspace_buffers())


def workspace_buffers() -> tuple[np.ndarray, np.ndarray]:
    """The integer and the float buffer a :class:`Workspace` is made of, no uniforms buffered.

    Two arrays cross into compiled code faster than seven: numba checks each array argument
    on every call from Python (:func:`invader_command`).
    """
    ints = np.zeros(3 * MAX_FIRING + 1, dtype=np.int64)
    ints[-1] = DRAW_BLOCK
    return ints, np.zeros(2 * MAX_FIRING + DRAW_BLOCK)


@register_jitable
def workspace_views(ints: np.ndarray, floats: np.ndarray) -> Workspace:
    """The :class:`Workspace` whose arrays are views of :func:`workspace_buffers`' two."""
    m = MAX_FIRING
    return Workspace(
        ints[0:m],
        floats[0:m],
        ints[m : 2 * m],
        ints[2 * m : 3 * m],
        floats[m : 2 * m],
        floats[2 * m :],
        ints[3 * m :],
    )


@register_jitable
def top_up(rng, ws: Workspace) -> None:
    """Make sure the workspace holds at least :data:`DRAWS_PER_STEP` unused uniforms.

    Uniforms come from ``rng.random()`` in blocks: the unused tail moves to the front and the
    rest is refilled, so the k-th uniform consumed is always the generator's k-th output.
    Called once per step, outside the per-rule loop, so the generator is touched rarely.
    """
    draws = ws.draws
    size = draws.shape[0]
    start = ws.cursor[0]
    left = size - start
    if left >= DRAWS_PER_STEP:
        return
    for k in range(left):
        draws[k] = draws[start + k]
    for k in range(left, size):
        draws[k] = rng.random()
    ws.cursor[0] = 0


@register_jitable
def _uniform(ws: Workspace) -> float:
    u = ws.draws[ws.cursor[0]]
    ws.cursor[0] += 1
    return u


@register_jitable
def select_actions(q: np.ndarray, n: int, epsilon: float, ws: Workspace) -> None:
    """Pick an action index ``ws.act[k]`` for each firing rule ``ws.idx[k]`` (Algorithm 1, 3-4).

    With probability ``epsilon`` a uniform random action, else ``argmax_a q(l, a)`` with ties
    broken uniformly at random, so a zero table acts at random. No uniform is used for the
    exploration test when ``epsilon == 0`` or for a unique maximum.
    """
    na = q.shape[1]
    for k in range(n):
        row = ws.idx[k]
        if epsilon > 0.0 and _uniform(ws) < epsilon:
            ws.act[k] = int(_uniform(ws) * na)
            continue
        # Two branch-free passes (max, then count): a compare-and-branch argmax mispredicts
        # on most of the 64 values a step looks at.
        best = q[row, 0]
        for a in range(1, na):
            best = max(best, q[row, a])
        ties = 0
        choice = 0
        for a in range(na - 1, -1, -1):
            hit = q[row, a] == best
            ties += hit
            choice = a if hit else choice
        if ties > 1:
            pick = int(_uniform(ws) * ties)
            for a in range(na):
                if q[row, a] == best:
                    if pick == 0:
                        choice = a
                        break
                    pick -= 1
        ws.act[k] = choice


@register_jitable
def defuzzify(w: np.ndarray, act: np.ndarray, n: int, actions: np.ndarray, mode: int) -> float:
    """Output heading ``U`` [rad]: ``sum phi_l a_l`` (eq. 4) or the circular mean."""
    if mode == CIRCULAR:
        s = 0.0
        c = 0.0
        for k in range(n):
            s += w[k] * math.sin(actions[act[k]])
            c += w[k] * math.cos(actions[act[k]])
        return math.atan2(s, c)
    u = 0.0
    for k in range(n):
        u += w[k] * actions[act[k]]
    return u


@register_jitable
def q_value(q: np.ndarray, idx: np.ndarray, w: np.ndarray, act: np.ndarray, n: int) -> float:
    """Value of the chosen actions, ``Q(x) = sum phi_l q(l, a_l)`` (eq. 6)."""
    total = 0.0
    for k in range(n):
        total += w[k] * q[idx[k], act[k]]
    return total


@register_jitable
def greedy_value(q: np.ndarray, idx: np.ndarray, w: np.ndarray, n: int) -> float:
    """Greedy value ``Q*(x) = sum phi_l max_a q(l, a)`` (eq. 7)."""
    total = 0.0
    for k in range(n):
        row = idx[k]
        best = q[row, 0]
        for a in range(1, q.shape[1]):
            best = max(best, q[row, a])
        total += w[k] * best
    return total


@register_jitable
def fql_act(
    q: np.ndarray,
    rb: RuleBase,
    f: StepFactors,
    ix: float,
    iy: float,
    gx: float,
    gy: float,
    p: KernelParams,
    ws: Workspace,
    fired: int,
) -> tuple[int, float, float]:
    """Choose this step's heading: returns ``(n firing, U [rad], Q(x_t))`` (eqs. 4-6).

    ``fired >= 0`` says ``ws.idx``/``ws.w`` already hold this state's ``fired`` firing rules
    (the compiled loop reuses what :func:`fql_learn` computed for ``Q*``); ``-1`` fuzzifies.
    The caller tops up the random draws first (:func:`top_up`).
    """
    n = fired
    if n < 0:
        theta, d1, d2 = state_inputs(ix, iy, gx, gy, p.territory_x, p.territory_y, rb.d_centres[-1])
        n = fire_rules(theta, d1, d2, rb, ws.idx, ws.w)
    heading, q_taken = act_on_rules(q, rb, f, ws, n)
    return n, heading, q_taken


@register_jitable
def act_on_rules(
    q: np.ndarray, rb: RuleBase, f: StepFactors, ws: Workspace, n: int
) -> tuple[float, float]:
    """Actions for the ``n`` firing rules in ``ws.idx``/``ws.w``: ``(U [rad], Q(x_t))``.

    :func:`fql_act` once the state is fuzzified (a learner fed fuzzy inputs calls this).
    """
    select_actions(q, n, f.epsilon, ws)
    heading = defuzzify(ws.w, ws.act, n, rb.actions, f.defuzz)
    return heading, q_value(q, ws.idx, ws.w, ws.act, n)


@register_jitable
def fql_learn(
    q: np.ndarray,
    rb: RuleBase,
    f: StepFactors,
    ws: Workspace,
    n: int,
    q_taken: float,
    r: float,
    ix: float,
    iy: float,
    gx: float,
    gy: float,
    done: bool,
    p: KernelParams,
) -> int:
    """Temporal difference (eq. 8) and update of the rules that fired (eq. 9).

    ``(ix, iy, gx, gy)`` is the new state ``x_{t+1}``. ``Q*(x_{t+1})`` (eq. 7) uses ``q``
    before this update and is 0 when the step ended the game. The new state's firing rules
    are left in ``ws.idx_next``/``ws.w_next``; returns their count (-1 when ``done``).
    """
    q_next = 0.0
    m = -1
    if not done:
        theta, d1, d2 = state_inputs(ix, iy, gx, gy, p.territory_x, p.territory_y, rb.d_centres[-1])
        m = fire_rules(theta, d1, d2, rb, ws.idx_next, ws.w_next)
        q_next = greedy_value(q, ws.idx_next, ws.w_next, m)
    update_rules(q, f, ws, n, q_taken, r, q_next)
    return m


@register_jitable
def update_rules(
    q: np.ndarray, f: StepFactors, ws: Workspace, n: int, q_taken: float, r: float, q_next: float
) -> None:
    """Temporal difference (eq. 8) with ``Q*(x_{t+1}) = q_next``; update the ``n`` rules (eq. 9).

    :func:`fql_learn` once ``Q*`` is known (a learner fed fuzzy inputs calls this).
    """
    td = r + f.gamma * q_next - q_taken
    for k in range(n):
        q[ws.idx[k], ws.act[k]] += f.alpha * td * ws.w[k]


@register_jitable
def adopt_next(ws: Workspace, m: int) -> None:
    """Make the next state's ``m`` firing rules (from :func:`fql_learn`) the current ones."""
    for k in range(m):
        ws.idx[k] = ws.idx_next[k]
        ws.w[k] = ws.w_next[k]


def pack_constants(rule_base: RuleBase, factors: StepFactors, config: GameConfig) -> np.ndarray:
    """Everything fixed during a game as one float array, for :func:`unpack_constants`.

    ``[n_theta, n_d, n_actions, theta centres, d centres, actions, factors, kernel params]``.
    """
    rb = rule_base
    sizes = [len(rb.theta_centres), len(rb.d_centres), len(rb.actions)]
    return np.concatenate(
        [
            np.array(sizes, dtype=np.float64),
            rb.theta_centres,
            rb.d_centres,
            rb.actions,
            np.array(factors, dtype=np.float64),
            np.array(config.kernel(), dtype=np.float64),
        ]
    )


@register_jitable
def unpack_constants(c: np.ndarray) -> tuple[RuleBase, StepFactors, KernelParams]:
    """The rule base, factors and kernel parameters of :func:`pack_constants` (views)."""
    a = 3
    b = a + int(c[0])
    d = b + int(c[1])
    e = d + int(c[2])
    v = c[e : e + 6]
    f = StepFactors(v[0], v[1], v[2], v[3], v[4], int(v[5]))
    return RuleBase(c[a:b], c[b:d], c[d:e]), f, kernel_params_from(c[e + 6 :])


@register_jitable
def invader_command(
    q: np.ndarray,
    constants: np.ndarray,
    ints: np.ndarray,
    floats: np.ndarray,
    ix: float,
    iy: float,
    iphi: float,
    gx: float,
    gy: float,
) -> tuple[int, float, float]:
    """One step's :func:`fql_act` and steering, from flat arrays: ``(n, Q(x_t), omega [rad/s])``.

    The per-step policy calls this from Python every control period. Numba checks every
    argument on each call: every field of a tuple argument (about 9 us for :func:`fql_act`'s
    arguments, a tenth of a physics step), about 65 ns per array, so the tuples travel as
    :func:`pack_constants` and the two workspace buffers and are rebuilt here (views).
    """
    rb, f, p = unpack_constants(constants)
    ws = workspace_views(ints, floats)
    n, heading, q_taken = fql_act(q, rb, f, ix, iy, gx, gy, p, ws, -1)
    return n, q_taken, steer(heading, iphi, p.max_turn_rate, p.dt)


@register_jitable
def invader_learn(
    q: np.ndarray,
    constants: np.ndarray,
    ints: np.ndarray,
    floats: np.ndarray,
    ix0: float,
    iy0: float,
    gx0: float,
    gy0: float,
    ix1: float,
    iy1: float,
    gx1: float,
    gy1: float,
    n: int,
    q_taken: float,
    done: bool,
) -> None:
    """Reward (eq. 12) and :func:`fql_learn` from flat arguments (see :func:`invader_command`).

    ``(ix0, iy0, gx0, gy0)`` are the positions [units] at ``t``, ``(ix1, ...)`` at ``t + 1``
    (floats: filling two arrays from Python would cost more than the call's own checks).
    """
    rb, f, p = unpack_constants(constants)
    ws = workspace_views(ints, floats)
    r = position_reward(
        ix0, iy0, gx0, gy0, ix1, iy1, gx1, gy1, p.territory_x, p.territory_y, f.reward_k, f.reward_j
    )
    fql_learn(q, rb, f, ws, n, q_taken, r, ix1, iy1, gx1, gy1, done, p)


top_up_compiled = jit.compiled(top_up)
invader_command_compiled = jit.compiled(invader_command)
invader_learn_compiled = jit.compiled(invader_learn)


class FQLPolicy:
    """What every FQL invader policy holds: its Q-table, factors, generator and constants.

    ``q`` (float64, rules x actions) is updated in place when ``factors.alpha > 0``; every
    exploration draw comes from ``rng``; the kernel constants come from ``config``.

    ``compiled=False`` runs the plain Python form of the same functions (the benchmark
    baseline and the equivalence test's reference). A subclass builds its workspaces in
    :meth:`_setup`.
    """

    name = "fql"

    def __init__(
        self,
        q: np.ndarray,
        rule_base: RuleBase,
        factors: StepFactors,
        config: GameConfig,
        rng: np.random.Generator,
        compiled: bool = True,
    ) -> None:
        if q.shape != (rule_base.n_rules, rule_base.n_actions) or q.dtype != np.float64:
            raise ValueError(
                f"qtable: expected float64 shape ({rule_base.n_rules}, {rule_base.n_actions}), "
                f"got {q.dtype} {q.shape}"
            )
        self.q, self.rule_base, self.factors, self.rng = q, rule_base, factors, rng
        self._p = config.kernel()
        self._setup(config, compiled)

    def _setup(self, config: GameConfig, compiled: bool) -> None:
        raise NotImplementedError


class FQLInvader(FQLPolicy):
    """The learning invader as a per-step policy for :func:`sim.core.game.play_game`.

    It learns in :meth:`observe` when ``factors.alpha > 0`` (see :class:`FQLPolicy`).
    """

    def _setup(self, config: GameConfig, compiled: bool) -> None:
        q, rule_base, factors = self.q, self.rule_base, self.factors
        self._ints, self._floats = workspace_buffers()
        self._ws = workspace_views(self._ints, self._floats)
        self._compiled = compiled
        self._top_up = top_up_compiled.dispatcher if compiled else top_up
        # The builds themselves, resolved once: a step calls them without the lazy wrapper.
        if compiled:
            self._command = invader_command_compiled.dispatcher
            self._learn = invader_learn_compiled.dispatcher
        # Everything but the poses, as the flat arrays the step functions take.
        self._fixed = (q, pack_constants(rule_base, factors, config), self._ints, self._floats)
        self._n = 0
        self._q_taken = 0.0

    def reset(self) -> None:
        # Each game starts with no buffered uniforms, as the compiled loop does.
        self._ws.cursor[0] = DRAW_BLOCK
        self._n = 0

    def command(self, state: GameState) -> float:
        i, g = state
        if DRAW_BLOCK - self._ws.cursor[0] < DRAWS_PER_STEP:
            self._top_up(self.rng, self._ws)
        if self._compiled:
            self._n, self._q_taken, omega = self._command(*self._fixed, i.x, i.y, i.phi, g.x, g.y)
            return omega
        # Plain Python calls the step functions directly, without the flat packing that only
        # makes the compiled call cheap: the baseline is the algorithm, not the plumbing.
        p = self._p
        self._n, heading, self._q_taken = fql_act(
            self.q, self.rule_base, self.factors, i.x, i.y, g.x, g.y, p, self._ws, -1
        )
        return steer(heading, i.phi, p.max_turn_rate, p.dt)

    def observe(self, state: GameState, next_state: GameState, done: bool) -> None:
        if self.factors.alpha == 0.0:
            return
        (i0, g0), (i1, g1) = state, next_state
        if self._compiled:
            self._learn(
                *self._fixed,
                i0.x,
                i0.y,
                g0.x,
                g0.y,
                i1.x,
                i1.y,
                g1.x,
                g1.y,
                self._n,
                self._q_taken,
                done,
            )
            return
        p, f = self._p, self.factors
        tx, ty = p.territory_x, p.territory_y
        r = position_reward(
            i0.x, i0.y, g0.x, g0.y, i1.x, i1.y, g1.x, g1.y, tx, ty, f.reward_k, f.reward_j
        )
        fql_learn(
            self.q,
            self.rule_base,
            f,
            self._ws,
            self._n,
            self._q_taken,
            r,
            i1.x,
            i1.y,
            g1.x,
            g1.y,
            done,
            p,
        )
