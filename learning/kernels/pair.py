"""The whole game as one compiled loop: policies, steering, kinematics, rules, reward, update.

:func:`play_game_kernel` is the training hot path (about 16,000 games and 15-20 million control
steps for the paper's study). It composes exactly the ``register_jitable`` pieces that the
readable runner :func:`sim.core.game.play_game` composes, in the same order and with the same
random draws, so both produce identical games; ``tests/test_equivalence.py`` checks it.
:data:`play_game_compiled` is the numba build (see :func:`sim.util.jit.compiled`).
"""

from __future__ import annotations

import numpy as np

from learning.facl import (
    ACFactors,
    ACWorkspace,
    after_step,
    decide,
    is_learning,
    new_ac_workspace,
    reset_ac_workspace,
)
from learning.fql import (
    DRAW_BLOCK,
    DRAWS_PER_STEP,
    StepFactors,
    Workspace,
    adopt_next,
    fql_act,
    fql_learn,
    new_workspace,
    top_up,
)
from learning.fuzzy import RuleBase, default_rule_base
from learning.kernels.common import ac_floats, fql_floats, play_step, record_pose
from sim.core.config import GameConfig, KernelParams
from sim.core.inputs import position_reward
from sim.core.policies import INVADER_FQL, Pose, fixed_invader_heading, guard_heading, pose_array
from sim.core.record import TRAJECTORY_COLUMNS, GameRecord, record_from_buffer
from sim.core.rules import RUNNING, payoff
from sim.util import jit
from sim.util.jit import register_jitable


@register_jitable
def play_game_kernel(
    p: KernelParams,
    invader_kind: int,
    guard_kind: int,
    start: np.ndarray,
    q: np.ndarray,
    rb: RuleBase,
    f: StepFactors,
    rng,
    ws: Workspace,
    trajectory: np.ndarray,
) -> tuple[int, int, float]:
    """Play one kinematic game; return ``(outcome code, steps, payoff [units])``.

    ``start`` is ``[ix, iy, iphi, gx, gy, gphi]`` [units, rad]. The FQL invader
    (``invader_kind == INVADER_FQL``) reads ``q`` and, when ``f.alpha > 0``, updates it in
    place, drawing uniforms from ``rng`` through the workspace ``ws``; other invaders ignore
    ``q``, ``rb``, ``f`` and ``rng``. If ``trajectory`` has rows, it receives the game in
    :data:`sim.core.record.TRAJECTORY_COLUMNS` layout (it needs ``p.max_steps + 1`` rows); pass an
    empty ``(0, 8)`` array to skip recording.
    """
    ix, iy, iphi = start[0], start[1], start[2]
    gx, gy, gphi = start[3], start[4], start[5]
    record = trajectory.shape[0] > 0
    fql = invader_kind == INVADER_FQL
    learning = fql and f.alpha > 0.0
    ws.cursor[0] = DRAW_BLOCK
    n = 0
    fired = -1
    q_taken = 0.0
    if record:
        record_pose(trajectory, 0, ix, iy, iphi, gx, gy, gphi)
    steps = 0
    code = RUNNING
    while code == RUNNING:
        if fql:
            if DRAW_BLOCK - ws.cursor[0] < DRAWS_PER_STEP:
                top_up(rng, ws)
            n, desired, q_taken = fql_act(q, rb, f, ix, iy, gx, gy, p, ws, fired)
        else:
            desired = fixed_invader_heading(invader_kind, ix, iy, gx, gy, p)
        desired_g = guard_heading(guard_kind, ix, iy, gx, gy, p)
        nix, niy, niphi, ngx, ngy, ngphi, code = play_step(
            p, desired, desired_g, ix, iy, iphi, gx, gy, gphi, trajectory, steps, record
        )
        steps += 1
        if learning:
            tx, ty = p.territory_x, p.territory_y
            r = position_reward(ix, iy, gx, gy, nix, niy, ngx, ngy, tx, ty, f.reward_k, f.reward_j)
            fired = fql_learn(q, rb, f, ws, n, q_taken, r, nix, niy, ngx, ngy, code != RUNNING, p)
            # The new state's firing rules are the next step's: no second fuzzification.
            adopt_next(ws, fired)
        ix, iy, iphi, gx, gy, gphi = nix, niy, niphi, ngx, ngy, ngphi
    return code, steps, payoff(ix, iy, p)


play_game_compiled = jit.compiled(play_game_kernel)
"""The compiled :func:`play_game_kernel` (same signature and results)."""


class CompiledGames:
    """Plays kinematic games through :data:`play_game_compiled`, reusing one workspace.

    Not thread-safe: give each thread its own instance.
    """

    def __init__(self, config: GameConfig | None = None, rule_base: RuleBase | None = None):
        self.config = config or GameConfig()
        self.rule_base = rule_base or default_rule_base()
        self._p = self.config.kernel()
        self._ws = new_workspace()
        self._no_trajectory = np.zeros((0, len(TRAJECTORY_COLUMNS)))
        self._trajectory = np.zeros((self._p.max_steps + 1, len(TRAJECTORY_COLUMNS)))
        self._unused_q = np.zeros((self.rule_base.n_rules, self.rule_base.n_actions))
        self._unused_rng = np.random.default_rng(0)

    def play(
        self,
        invader: int,
        guard: int,
        invader_start: Pose,
        guard_start: Pose,
        q: np.ndarray | None = None,
        factors: StepFactors | None = None,
        rng: np.random.Generator | None = None,
    ) -> tuple[int, int, float]:
        """One game without a trajectory: ``(outcome code, steps, payoff [units])``.

        ``invader``/``guard`` are policy codes (:mod:`sim.core.policies`). The FQL invader needs
        ``q`` (updated in place when ``factors.alpha > 0``), ``factors`` and ``rng``.
        """
        return self._run(invader, guard, invader_start, guard_start, q, factors, rng, False)

    def record(
        self,
        invader: int,
        guard: int,
        invader_start: Pose,
        guard_start: Pose,
        q: np.ndarray | None = None,
        factors: StepFactors | None = None,
        rng: np.random.Generator | None = None,
    ) -> GameRecord:
        """Like :meth:`play`, returning the full :class:`~sim.core.record.GameRecord`."""
        code, steps, value = self._run(
            invader, guard, invader_start, guard_start, q, factors, rng, True
        )
        return record_from_buffer(self._trajectory, code, steps, value, self._p.dt)

    def _run(self, invader, guard, invader_start, guard_start, q, factors, rng, keep):
        if invader == INVADER_FQL and (q is None or factors is None or rng is None):
            raise ValueError("the FQL invader needs q, factors and rng")
        f = factors if factors is not None else StepFactors(0.0, 0.0, 0.0, 0.0, 0.0, 0)
        code, steps, value = play_game_compiled(
            self._p,
            int(invader),
            int(guard),
            pose_array(invader_start, guard_start),
            q if q is not None else self._unused_q,
            self.rule_base,
            fql_floats(f),
            rng if rng is not None else self._unused_rng,
            self._ws,
            self._trajectory if keep else self._no_trajectory,
        )
        return int(code), int(steps), float(value)


@register_jitable
def play_facl_kernel(
    p: KernelParams,
    guard_kind: int,
    start: np.ndarray,
    actor: np.ndarray,
    critic: np.ndarray,
    rb: RuleBase,
    f: ACFactors,
    rng,
    ws: ACWorkspace,
    trajectory: np.ndarray,
) -> tuple[int, int, float]:
    """:func:`play_game_kernel` for the actor-critic invader (:mod:`learning.facl`).

    A decision every ``f.hold`` control steps, held in between; learning (``actor`` and
    ``critic`` updated in place) when ``f`` has a step size; ``rng`` draws the exploration.
    """
    ix, iy, iphi = start[0], start[1], start[2]
    gx, gy, gphi = start[3], start[4], start[5]
    record = trajectory.shape[0] > 0
    learning = is_learning(f)
    reset_ac_workspace(ws)
    desired = 0.0
    if record:
        record_pose(trajectory, 0, ix, iy, iphi, gx, gy, gphi)
    steps = 0
    code = RUNNING
    while code == RUNNING:
        if steps % f.hold == 0:
            desired = decide(actor, critic, rb, f, ix, iy, iphi, gx, gy, p, ws, rng, learning)
        desired_g = guard_heading(guard_kind, ix, iy, gx, gy, p)
        nix, niy, niphi, ngx, ngy, ngphi, code = play_step(
            p, desired, desired_g, ix, iy, iphi, gx, gy, gphi, trajectory, steps, record
        )
        steps += 1
        if learning:
            after_step(
                actor, critic, f, ws, 1.0, ix, iy, gx, gy, nix, niy, ngx, ngy, code != RUNNING, p
            )
        ix, iy, iphi, gx, gy, gphi = nix, niy, niphi, ngx, ngy, ngphi
    return code, steps, payoff(ix, iy, p)


play_facl_compiled = jit.compiled(play_facl_kernel)
"""The compiled :func:`play_facl_kernel`."""


class CompiledACGames:
    """Plays actor-critic games through :data:`play_facl_compiled`, reusing one workspace."""

    def __init__(
        self, heading_sets: int, config: GameConfig | None = None, rule_base: RuleBase | None = None
    ):
        self.config = config or GameConfig()
        self.rule_base = rule_base or default_rule_base()
        self._p = self.config.kernel()
        self._ws = new_ac_workspace(self.rule_base.n_rules, heading_sets)
        self._no_trajectory = np.zeros((0, len(TRAJECTORY_COLUMNS)))
        self._trajectory = np.zeros((self._p.max_steps + 1, len(TRAJECTORY_COLUMNS)))

    def play(
        self,
        guard: int,
        invader_start: Pose,
        guard_start: Pose,
        actor: np.ndarray,
        critic: np.ndarray,
        factors: ACFactors,
        rng: np.random.Generator,
        record: bool = False,
    ) -> tuple[int, int, float, GameRecord | None]:
        """One game: ``(outcome code, steps, payoff [units], GameRecord or None)``.

        ``guard`` is a policy code (:mod:`sim.core.policies`); ``actor`` and ``critic`` are updated
        in place when ``factors`` has a step size.
        """
        # Compiled code does not check bounds: the traces must fit the critic exactly.
        if actor.shape != (self.rule_base.n_rules,) or critic.size != self._ws.trace_v.size:
            raise ValueError(
                f"actor-critic tables: shapes {actor.shape}, {critic.shape} do not fit this "
                f"player's {self.rule_base.n_rules} rules x "
                f"{self._ws.trace_v.size // self.rule_base.n_rules} heading sets"
            )
        code, steps, value = play_facl_compiled(
            self._p,
            int(guard),
            pose_array(invader_start, guard_start),
            actor,
            critic,
            self.rule_base,
            ac_floats(factors),
            rng,
            self._ws,
            self._trajectory if record else self._no_trajectory,
        )
        rec = None
        if record:
            rec = record_from_buffer(self._trajectory, code, steps, value, self._p.dt)
        return int(code), int(steps), float(value), rec
