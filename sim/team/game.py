"""Team games on the kinematic model: the readable per-step runner and the compiled loop.

:func:`play_team_game` plays one game step by step in Python, the players as policy objects
(:class:`TeamInvaders`, :class:`TeamGuards`). :func:`team_game_kernel` is the same game as one
loop, compiled as :data:`team_game_compiled` (:class:`CompiledTeamGames` drives it); both
compose the very same ``register_jitable`` rules of :mod:`sim.team.rules` in the same order, and
tests keep them bit-identical (and ``1v1`` identical to :func:`sim.core.game.play_game`).

Trajectory layout (:func:`trajectory_columns`): row ``k`` is the state at ``t = k dt``, the
poses of ``I_0 .. I_{N-1}`` then ``G_0 .. G_{M-1}`` (x, y, phi each), then the turn rates
applied from ``k`` to ``k + 1`` of the invaders and of the guards (NaN once an invader has
finished, and on the last row). For ``1v1`` it is :data:`sim.core.record.TRAJECTORY_COLUMNS`.
"""

from __future__ import annotations

import io
import math
from dataclasses import dataclass

import numpy as np

from sim.core.config import GameConfig, KernelParams, kernel_params_from
from sim.core.policies import GUARD_OPTIMAL_R, INVADER_NE_R
from sim.core.record import TRAJECTORY_COLUMNS, GameRecord
from sim.core.rules import OUTCOME_NAMES, RUNNING, payoff
from sim.team.assignment import AssignmentWorkspace
from sim.team.backend import TeamBackend
from sim.team.rules import (
    MAX_PLAYERS,
    TEAM_GUARDS,
    TEAM_INVADERS,
    TeamConfig,
    TeamWorkspace,
    guard_headings,
    invader_headings,
    move_team,
    new_team_workspace,
    pair_tables,
    reached_count,
    steer_team,
    team_headings,
    team_kind,
    team_payoff,
    update_outcomes,
)
from sim.util import atomic, jit
from sim.util.jit import register_jitable


def trajectory_columns(n: int, m: int) -> tuple[str, ...]:
    """Column names of an ``n``v``m`` trajectory (``1v1``: the two-player game's columns)."""
    if n == m == 1:
        return TRAJECTORY_COLUMNS
    poses = [f"{role}{k}_{q}" for role, count in (("invader", n), ("guard", m))
             for k in range(count) for q in ("x", "y", "phi")]  # fmt: skip
    omegas = [f"{role}{k}_omega" for role, count in (("invader", n), ("guard", m))
              for k in range(count)]  # fmt: skip
    return (*poses, *omegas)


@dataclass(frozen=True)
class TeamRecord:
    """One team game: outcome, payoff and steps of every invader, the team figures, the path."""

    outcomes: tuple[str, ...]
    """Each invader's ``captured``, ``reached`` or ``timeout``."""
    payoffs: tuple[float, ...]
    """Each invader's distance to T when it finished [units]."""
    invader_steps: tuple[int, ...]
    """The control step at which each invader finished [-]."""
    steps: int
    """Control steps of the whole game [-]."""
    dt: float
    """Control period [s]."""
    n_guards: int
    """``M`` [-]."""
    trajectory: np.ndarray | None = None
    """``(steps + 1, 4 (N + M))`` in :func:`trajectory_columns` layout, or ``None``."""

    @property
    def n_invaders(self) -> int:
        """``N`` [-]."""
        return len(self.outcomes)

    @property
    def team_payoff(self) -> float:
        """The mean of the invaders' payoffs [units] (invaders minimise, guards maximise)."""
        return float(_mean(np.array(self.payoffs)))

    @property
    def reached(self) -> int:
        """How many invaders reached the territory [-]."""
        return sum(o == "reached" for o in self.outcomes)

    @property
    def duration_s(self) -> float:
        """Game time [s]."""
        return self.steps * self.dt

    def summary(self) -> dict:
        """The headline numbers as a JSON-ready dict (``payoff`` is the team payoff)."""
        return {
            "payoff": self.team_payoff,
            "reached": self.reached,
            "invaders": [
                {"outcome": o, "payoff": float(v), "steps": int(s)}
                for o, v, s in zip(self.outcomes, self.payoffs, self.invader_steps, strict=True)
            ],
            "steps": int(self.steps),
            "duration_s": float(self.duration_s),
        }

    def to_csv(self, path: str) -> None:
        """Write the trajectory as CSV (``step, t_s``, then :func:`trajectory_columns`)."""
        if self.trajectory is None:
            raise ValueError("to_csv: the game was played without a trajectory")
        columns = trajectory_columns(self.n_invaders, self.n_guards)
        buf = io.StringIO()
        steps = np.arange(self.steps + 1)
        np.savetxt(
            buf,
            np.column_stack([steps, steps * self.dt, self.trajectory]),
            delimiter=",",
            header=",".join(("step", "t_s", *columns)),
            comments="",
            fmt=["%d", "%.2f"] + ["%.17g"] * len(columns),
        )
        atomic.write_text(path, buf.getvalue())

    def game_record(self) -> GameRecord:
        """A ``1v1`` game as the two-player :class:`sim.core.record.GameRecord` (same layout)."""
        if self.n_invaders != 1 or self.n_guards != 1 or self.trajectory is None:
            raise ValueError("game_record: only a recorded 1v1 team game is a two-player game")
        return GameRecord(
            trajectory=self.trajectory,
            outcome=self.outcomes[0],
            payoff=self.payoffs[0],
            steps=self.steps,
            dt=self.dt,
        )


def _mean(values: np.ndarray) -> float:
    # The loops' own sum, in index order (team_payoff), so every path gives the same bits.
    total = 0.0
    for v in values:
        total += float(v)
    return total / len(values)


class TeamInvaders:
    """The benchmark invader team: ``ne``, ``ne-r`` (pairwise NE) or ``straight`` (§6).

    ``ne`` steers each invader towards its ``P*`` against its most constraining guard, ``ne-r``
    towards its ``M*`` (the radius-aware pairwise values); they are benchmarks, not proven
    equilibria of the team game.
    """

    def __init__(self, config: GameConfig, strategy: str) -> None:
        self.kind = team_kind("invaders", strategy, TEAM_INVADERS)
        self.name = strategy
        self._p = config.kernel()
        self._ws = new_team_workspace()

    def headings(
        self, inv: np.ndarray, status: np.ndarray, grd: np.ndarray, out: np.ndarray
    ) -> None:
        """Desired headings [rad] of the invaders still playing, into ``out``."""
        pair_tables(inv, status, grd, self._p, self._ws, self.kind == INVADER_NE_R)
        invader_headings(self.kind, inv, status, len(grd), self._p, self._ws, out)


class TeamGuards:
    """The guard team: ``optimal``, ``optimal-r`` (assignments) or ``irrational`` (nearest).

    ``optimal`` assigns guards to invaders by pairwise values from ``P*``, ``optimal-r`` by
    pairwise values from ``M*`` (the capture radius counts).
    """

    def __init__(self, config: GameConfig, strategy: str) -> None:
        self.kind = team_kind("guards", strategy, TEAM_GUARDS)
        self.name = strategy
        self._p = config.kernel()
        self._ws = new_team_workspace()

    def headings(
        self, inv: np.ndarray, status: np.ndarray, grd: np.ndarray, out: np.ndarray
    ) -> None:
        """Desired headings [rad] of every guard, into ``out``."""
        pair_tables(inv, status, grd, self._p, self._ws, self.kind == GUARD_OPTIMAL_R)
        guard_headings(self.kind, inv, status, grd, self._ws, out)


def play_team_game(
    team: TeamConfig,
    invaders: str = "ne",
    guards: str = "optimal",
    backend: TeamBackend | None = None,
) -> TeamRecord:
    """Play one team game step by step and return its record.

    Every player chooses from the same state; all move one control period; then every
    invader still playing is checked, in index order (docs/rules.md §6). The game ends when
    no invader plays (at the time limit the rest end as ``timeout``). Without ``backend`` the
    players move by :func:`sim.team.rules.move_team` on the kinematic model, every rule run as plain
    Python. With one, the players choose from the poses it reports as seen, it moves them, and
    the rules judge its true poses and count its body contacts (the robots' touch rule); the
    players' choice and the rules then run as compiled code (:data:`team_commands_compiled`,
    the same functions: the same bits, tests compare them), since every step of a game on the
    robots pays for them.
    """
    if backend is not None:
        return _play_on(backend, team, invaders, guards)
    p = team.game.kernel()
    invader_team = TeamInvaders(team.game, invaders)
    guard_team = TeamGuards(team.game, guards)
    inv, grd = team.start_arrays()
    n, m = len(inv), len(grd)
    status = np.full(n, RUNNING, dtype=np.int64)
    finished = np.zeros(n, dtype=np.int64)
    head_i, head_g = np.zeros(n), np.zeros(m)
    w_i, w_g = np.zeros(n), np.zeros(m)
    rows = [np.concatenate([inv.ravel(), grd.ravel(), np.full(n + m, math.nan)])]
    steps = 0
    playing = n
    while playing > 0:
        invader_team.headings(inv, status, grd, head_i)
        guard_team.headings(inv, status, grd, head_g)
        move_team(inv, status, grd, head_i, head_g, p, w_i, w_g)
        rows[-1][3 * (n + m) :] = np.concatenate([w_i, w_g])
        steps += 1
        playing = update_outcomes(inv, status, finished, grd, steps, p)
        rows.append(np.concatenate([inv.ravel(), grd.ravel(), np.full(n + m, math.nan)]))
    return _record(inv, status, finished, steps, p, m, np.array(rows))


def _record(inv, status, finished, steps, p, m, trajectory) -> TeamRecord:
    n = len(inv)
    return TeamRecord(
        outcomes=tuple(OUTCOME_NAMES[int(s)] for s in status),
        payoffs=tuple(float(payoff(inv[i, 0], inv[i, 1], p)) for i in range(n)),
        invader_steps=tuple(int(s) for s in finished),
        steps=steps,
        dt=p.dt,
        n_guards=m,
        trajectory=trajectory,
    )


def _play_on(backend: TeamBackend, team: TeamConfig, invaders: str, guards: str) -> TeamRecord:
    # The hot loop of every team game on the robots (scripts/bench/team_physics.py): one
    # compiled call for the players' commands, one for the rules, rows written in place.
    p = team.game.kernel()
    values = np.array(p, dtype=np.float64)
    inv_kind = team_kind("invaders", invaders, TEAM_INVADERS)
    guard_kind = team_kind("guards", guards, TEAM_GUARDS)
    inv, grd, seen_inv, seen_grd, _ = backend.reset(*team.start_arrays())
    n, m = len(inv), len(grd)
    status = np.full(n, RUNNING, dtype=np.int64)
    finished = np.zeros(n, dtype=np.int64)
    heads = np.zeros((4, MAX_PLAYERS))
    w_i, w_g = heads[2, :n], heads[3, :m]
    ws = new_team_workspace()
    # The workspace as its six arrays: numba types a tuple argument field by field on every
    # call (5 us a step), an array in a fraction of a microsecond.
    scratch = (ws.pairs, ws.values, ws.column_invader, ws.target, *ws.assign)
    poses = 3 * (n + m)
    traj = np.full((p.max_steps + 1, 4 * (n + m)), math.nan)
    traj[0, : 3 * n] = inv.ravel()
    traj[0, 3 * n : poses] = grd.ravel()
    commands, rules, step = team_commands_compiled, team_rules_compiled, backend.step
    steps = 0
    playing = n
    while playing > 0:
        commands(inv_kind, guard_kind, seen_inv, status, seen_grd, values, *scratch, heads)
        traj[steps, poses : poses + n] = w_i
        traj[steps, poses + n :] = w_g
        inv, grd, seen_inv, seen_grd, contact = step(w_i, w_g, status == RUNNING)
        steps += 1
        playing = rules(inv, status, finished, grd, steps, values, contact)
        traj[steps, : 3 * n] = inv.ravel()
        traj[steps, 3 * n : poses] = grd.ravel()
    return _record(inv, status, finished, steps, p, m, traj[: steps + 1].copy())


@register_jitable
def team_commands(
    invader_kind: int,
    guard_kind: int,
    inv: np.ndarray,
    status: np.ndarray,
    grd: np.ndarray,
    values: np.ndarray,
    pairs: np.ndarray,
    assignment_values: np.ndarray,
    column_invader: np.ndarray,
    target: np.ndarray,
    assign_floats: np.ndarray,
    assign_ints: np.ndarray,
    heads: np.ndarray,
) -> None:
    """Every player's turn-rate command [rad/s] from the poses ``inv`` / ``grd`` it sees.

    The invader team's and the guard team's desired headings, then the steering rule, as
    :func:`play_team_game`'s players choose them: the invaders' commands into
    ``heads[2, :N]`` (NaN once finished), the guards' into ``heads[3, :M]`` (``heads`` is a
    ``float64[4, 8]`` scratch). ``values`` is ``np.array(KernelParams)`` and the six arrays
    after it are a :class:`sim.team.rules.TeamWorkspace`'s, in its order: numba checks every field
    of a tuple argument on each call, which costs more than this.
    """
    p = kernel_params_from(values)
    ws = TeamWorkspace(
        pairs, assignment_values, column_invader, target,
        AssignmentWorkspace(assign_floats, assign_ints),
    )  # fmt: skip
    team_headings(invader_kind, guard_kind, inv, status, grd, p, ws, heads[0], heads[1])
    steer_team(inv, status, grd, heads[0], heads[1], p, heads[2], heads[3])


team_commands_compiled = jit.compiled(team_commands)
"""The compiled :func:`team_commands`."""


@register_jitable
def team_rules(
    inv: np.ndarray,
    status: np.ndarray,
    finished: np.ndarray,
    grd: np.ndarray,
    steps: int,
    values: np.ndarray,
    contact: np.ndarray,
) -> int:
    """:func:`sim.team.rules.update_outcomes` on a backend's true poses and contacts (compiled)."""
    p = kernel_params_from(values)
    return update_outcomes(inv, status, finished, grd, steps, p, contact)


team_rules_compiled = jit.compiled(team_rules)
"""The compiled :func:`team_rules`."""


# -- the compiled whole game ------------------------------------------------------------------


@register_jitable
def team_game_kernel(
    p: KernelParams,
    invader_kind: int,
    guard_kind: int,
    inv: np.ndarray,
    grd: np.ndarray,
    status: np.ndarray,
    finished: np.ndarray,
    heads: np.ndarray,
    ws: TeamWorkspace,
    trajectory: np.ndarray,
) -> int:
    """Play one team game from the poses in ``inv`` / ``grd``; return the control steps.

    ``inv`` (``float64[N, 3]``) and ``grd`` (``float64[M, 3]``) hold the starts and receive the
    final poses [units, rad]; ``status`` (``int64[N]``, all ``RUNNING`` on entry) receives each
    invader's outcome code and ``finished`` the step it finished at; ``heads`` is a
    ``float64[4, 8]`` scratch of desired headings and commands. If ``trajectory`` has rows
    (``p.max_steps + 1`` of :func:`trajectory_columns` width) it receives the game; pass a
    ``(0, width)`` array to skip recording.
    """
    n, m = inv.shape[0], grd.shape[0]
    record = trajectory.shape[0] > 0
    head_i, head_g, w_i, w_g = heads[0], heads[1], heads[2], heads[3]
    if record:
        record_state(trajectory, 0, inv, n, grd, m)
    steps = 0
    playing = n
    while playing > 0:
        team_headings(invader_kind, guard_kind, inv, status, grd, p, ws, head_i, head_g)
        move_team(inv, status, grd, head_i, head_g, p, w_i, w_g)
        if record:
            base = 3 * (n + m)
            for i in range(n):
                trajectory[steps, base + i] = w_i[i]
            for g in range(m):
                trajectory[steps, base + n + g] = w_g[g]
        steps += 1
        playing = update_outcomes(inv, status, finished, grd, steps, p)
        if record:
            record_state(trajectory, steps, inv, n, grd, m)
    return steps


@register_jitable
def record_state(
    trajectory: np.ndarray, row: int, inv: np.ndarray, n: int, grd: np.ndarray, m: int
) -> None:
    """Every player's pose [units, rad] in row ``row`` of ``trajectory``; turn rates unknown."""
    for i in range(n):
        for q in range(3):
            trajectory[row, 3 * i + q] = inv[i, q]
    for g in range(m):
        for q in range(3):
            trajectory[row, 3 * (n + g) + q] = grd[g, q]
    for k in range(3 * (n + m), 4 * (n + m)):
        trajectory[row, k] = math.nan


team_game_compiled = jit.compiled(team_game_kernel)
"""The compiled :func:`team_game_kernel` (same signature and results)."""


@register_jitable
def team_result(inv: np.ndarray, status: np.ndarray, p) -> tuple[float, int]:
    """``(team payoff [units], reached count)`` of a finished game."""
    n = inv.shape[0]
    return team_payoff(inv, n, p), reached_count(status, n)


class CompiledTeamGames:
    """Plays kinematic team games through :data:`team_game_compiled`, reusing one workspace.

    Not thread-safe: give each thread its own instance.
    """

    def __init__(self, config: GameConfig | None = None) -> None:
        self.config = config or GameConfig()
        self._p = self.config.kernel()
        self._ws = new_team_workspace()
        self._heads = np.zeros((4, 8))

    def play(
        self,
        team: TeamConfig,
        invaders: str = "ne",
        guards: str = "optimal",
        record: bool = False,
    ) -> TeamRecord:
        """One game of ``team`` (its rules must be this player's ``config``)."""
        if team.game != self.config:
            raise ValueError("CompiledTeamGames.play: the team's game rules differ from mine")
        inv_kind = team_kind("invaders", invaders, TEAM_INVADERS)
        guard_kind = team_kind("guards", guards, TEAM_GUARDS)
        inv, grd = team.start_arrays()
        return self._run(inv_kind, guard_kind, inv, grd, record)

    def play_arrays(
        self, invader_kind: int, guard_kind: int, inv: np.ndarray, grd: np.ndarray
    ) -> tuple[float, int, int]:
        """The hot path: one game from pose arrays (overwritten with the final poses).

        Returns ``(team payoff [units], reached count, control steps)``; the starts are not
        checked (draw them with :func:`sim.team.rules.draw_team_starts` or check a
        :class:`sim.team.rules.TeamConfig`).
        """
        n = inv.shape[0]
        status = np.zeros(n, dtype=np.int64)
        finished = np.zeros(n, dtype=np.int64)
        steps = team_game_compiled(
            self._p, invader_kind, guard_kind, inv, grd, status, finished, self._heads,
            self._ws, _NO_TRAJECTORY[n + grd.shape[0]],
        )  # fmt: skip
        value, reached = team_result(inv, status, self._p)
        return float(value), int(reached), int(steps)

    def _run(self, inv_kind, guard_kind, inv, grd, record) -> TeamRecord:
        n, m = len(inv), len(grd)
        status = np.zeros(n, dtype=np.int64)
        finished = np.zeros(n, dtype=np.int64)
        width = 4 * (n + m)
        trajectory = np.zeros((self._p.max_steps + 1, width)) if record else _NO_TRAJECTORY[n + m]
        steps = team_game_compiled(
            self._p, inv_kind, guard_kind, inv, grd, status, finished, self._heads, self._ws,
            trajectory,
        )  # fmt: skip
        return TeamRecord(
            outcomes=tuple(OUTCOME_NAMES[int(s)] for s in status),
            payoffs=tuple(float(payoff(inv[i, 0], inv[i, 1], self._p)) for i in range(n)),
            invader_steps=tuple(int(s) for s in finished),
            steps=int(steps),
            dt=self._p.dt,
            n_guards=m,
            trajectory=trajectory[: steps + 1].copy() if record else None,
        )


_NO_TRAJECTORY = {k: np.zeros((0, 4 * k)) for k in range(2, 17)}
"""An empty trajectory of each width: the compiled loop then records nothing."""
