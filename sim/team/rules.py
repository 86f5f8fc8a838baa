"""The team game, many invaders against many guards, on the kinematic model (docs/rules.md §6).

``N`` invaders against ``M`` guards, ``1 <= N, M <= 8``; ``1v1`` is the game of §1 bit for bit.
This module holds the team's configuration (:class:`TeamConfig`, its starts and their checks)
and its rules as ``register_jitable`` functions over pose arrays: pairwise values, per-invader
termination, the team payoff, the guard teams' desired headings (``optimal``: an assignment of
guards to invaders by pairwise outcomes; ``irrational``: nearest chase) and the benchmark
invaders' (``ne``: pairwise NE against the most constraining guard; ``straight``). The
radius-aware pair ``optimal-r`` / ``ne-r`` is the same assignment and the same pairwise NE with
the pairwise values taken from ``M*`` (the safe point closest to T when the capture radius
counts) instead of ``P*``. The plain runner and the compiled whole-game loop
(:mod:`sim.team.game`) compose these same functions.

Pose arrays are ``float64[k, 3]`` rows ``(x [units], y [units], phi [rad])``; ``status`` is
``int64[N]`` of :mod:`sim.core.rules` outcome codes (``RUNNING`` while an invader plays).
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np

from sim.core.config import GameConfig
from sim.core.geometry import closest_interception_point, distance, heading_to, radius_aware_point
from sim.core.kinematics import euler_step, steer
from sim.core.policies import (
    GUARD_IRRATIONAL,
    GUARD_OPTIMAL,
    GUARD_OPTIMAL_R,
    INVADER_NE,
    INVADER_NE_R,
    INVADER_STRAIGHT,
    Pose,
)
from sim.core.rules import REACHED, RUNNING, outcome_given_capture, payoff, start_pose
from sim.team.assignment import (
    AssignmentWorkspace,
    assigned_column,
    new_assignment_workspace,
    solve_assignment,
)
from sim.util.jit import register_jitable
from sim.util.validate import ConfigError

MAX_PLAYERS = 8
"""Most players of one team [-]."""
MAX_COLUMNS = 2 * MAX_PLAYERS
"""Most assignment columns: ``n ceil(M / n) < M + n <= 16`` [-]."""
TIE_WEIGHT = 1e-6
"""Weight of the guard-invader distance [units/units] in the assignment values: it hands
ties (several guards against which an invader reaches first, V = 0) to the nearest guards."""

TEAM_GUARDS: dict[str, int] = {
    "optimal": GUARD_OPTIMAL,
    "irrational": GUARD_IRRATIONAL,
    "optimal-r": GUARD_OPTIMAL_R,
}
"""Guard team names: ``optimal`` (assignment by pairwise values from ``P*``), ``irrational``
(nearest), ``optimal-r`` (the same assignment, pairwise values from ``M*``)."""
TEAM_INVADERS: dict[str, int] = {
    "ne": INVADER_NE,
    "straight": INVADER_STRAIGHT,
    "ne-r": INVADER_NE_R,
}
"""Benchmark invader team names: ``ne`` (pairwise NE from ``P*``), ``straight`` (towards T),
``ne-r`` (pairwise NE from ``M*``)."""

DEFAULT_INVADER_STARTS: tuple[tuple[float, float], ...] = (
    (5.0, 5.0),
    (9.0, 5.0),
    (5.0, 9.0),
    (9.0, 9.0),
    (13.0, 5.0),
    (5.0, 13.0),
    (13.0, 9.0),
    (9.0, 13.0),
)
"""Default starts of invaders ``I_0 .. I_7`` [units], headings 0; ``N`` invaders take the first
``N`` (``I_0`` at the paper's (5, 5))."""
DEFAULT_GUARD_STARTS: tuple[tuple[float, float], ...] = (
    (5.0, 25.0),
    (10.0, 25.0),
    (15.0, 25.0),
    (20.0, 25.0),
    (25.0, 25.0),
    (25.0, 20.0),
    (25.0, 15.0),
    (25.0, 10.0),
)
"""Default starts of guards ``G_0 .. G_7`` [units], headings 0 (``G_0`` at the paper's (5, 25))."""

_TEAMS = re.compile(r"([0-9]+)v([0-9]+)")


def team_kind(field: str, name: object, table: dict[str, int]) -> int:
    """The code of strategy ``name`` in ``table`` (:data:`TEAM_GUARDS`, :data:`TEAM_INVADERS`).

    Otherwise a one-line :class:`ConfigError` naming ``field``: the paper's strategies, then the
    radius-aware ones (their names end in ``-r``).
    """
    if isinstance(name, str) and name in table:
        return table[name]
    paper = ", ".join(k for k in table if not k.endswith("-r"))
    radius = ", ".join(k for k in table if k.endswith("-r"))
    raise ConfigError(
        f"{field}: must be one of {paper}, got {name!r}; also allowed: {radius} (radius-aware)"
    )


def parse_teams(teams: object) -> tuple[int, int]:
    """``"NvM"`` as ``(N, M)``; a :class:`ConfigError` naming ``teams`` otherwise."""
    match = _TEAMS.fullmatch(teams) if isinstance(teams, str) else None
    n, m = (int(match[1]), int(match[2])) if match else (0, 0)
    if not (1 <= n <= MAX_PLAYERS and 1 <= m <= MAX_PLAYERS):
        raise ConfigError(f"teams: must be NvM with 1 <= N, M <= {MAX_PLAYERS}, got {teams!r}")
    return n, m


@dataclass(frozen=True)
class TeamConfig:
    """One team game: its shape ``teams = "NvM"``, every player's start and the rules.

    ``invader_starts`` / ``guard_starts`` hold ``N`` / ``M`` poses ``(x, y)`` or
    ``(x, y, phi)`` [units, rad]; ``None`` takes the first ``N`` / ``M`` of
    :data:`DEFAULT_INVADER_STARTS` / :data:`DEFAULT_GUARD_STARTS`. The starts are checked
    (docs/rules.md §6): every player inside the arena, every invader outside the territory and
    more than the capture distance from every guard; players of one team may stand anywhere
    relative to each other. They are stored as tuples of :class:`sim.core.policies.Pose`.
    """

    teams: str = "1v1"
    invader_starts: tuple | None = None
    guard_starts: tuple | None = None
    game: GameConfig = field(default_factory=GameConfig)

    def __post_init__(self) -> None:
        invaders, guards = check_team_starts(
            self.game, self.teams, self.invader_starts, self.guard_starts
        )
        object.__setattr__(self, "invader_starts", invaders)
        object.__setattr__(self, "guard_starts", guards)

    @property
    def n_invaders(self) -> int:
        """``N`` [-]."""
        return len(self.invader_starts)  # type: ignore[arg-type]

    @property
    def n_guards(self) -> int:
        """``M`` [-]."""
        return len(self.guard_starts)  # type: ignore[arg-type]

    def start_arrays(self) -> tuple[np.ndarray, np.ndarray]:
        """The starts as fresh ``float64[N, 3]`` and ``float64[M, 3]`` pose arrays."""
        return (
            np.array(self.invader_starts, dtype=np.float64).reshape(-1, 3),
            np.array(self.guard_starts, dtype=np.float64).reshape(-1, 3),
        )


def check_team_starts(
    config: GameConfig,
    teams: object,
    invader_starts: object = None,
    guard_starts: object = None,
    names: tuple[str, str] = ("invader_starts", "guard_starts"),
) -> tuple[tuple[Pose, ...], tuple[Pose, ...]]:
    """The start poses of a legal ``teams`` game, or a one-line :class:`ConfigError`.

    ``None`` takes the default starts. Every player inside the arena; every invader outside
    the territory and more than the capture distance from every guard (docs/rules.md §6).
    ``names`` are what the messages call the two lists (``--invader-start`` on the command
    line); a pose is named ``NAME[k]``, ``k`` from 0.
    """
    n, m = parse_teams(teams)
    invaders = _poses(names[0], invader_starts, DEFAULT_INVADER_STARTS, n, "invader", config)
    guards = _poses(names[1], guard_starts, DEFAULT_GUARD_STARTS, m, "guard", config)
    c = config
    for i, a in enumerate(invaders):
        d = distance(a.x, a.y, c.territory_x, c.territory_y)
        if d <= c.territory_radius:
            raise ConfigError(
                f"{names[0]}[{i}]: ({a.x:g}, {a.y:g}) is inside the territory; the "
                f"distance to ({c.territory_x:g}, {c.territory_y:g}) must exceed "
                f"{c.territory_radius:g}"
            )
        for g, b in enumerate(guards):
            d = distance(a.x, a.y, b.x, b.y)
            if d <= c.capture_distance:
                raise ConfigError(
                    f"{names[0]}[{i}]: starts {d:g} from {names[1]}[{g}], within the "
                    f"capture distance; allowed distance > {c.capture_distance:g}"
                )
    return invaders, guards


def _poses(
    name: str, value: object, default: tuple, count: int, role: str, config: GameConfig
) -> tuple[Pose, ...]:
    if value is None:
        value = default[:count]
    try:
        items = list(value)  # type: ignore[call-overload]
    except TypeError:
        raise ConfigError(f"{name}: must be a list of (x, y[, phi]) poses, got {value!r}") from None
    if len(items) != count:
        raise ConfigError(
            f"{name}: needs {count} start{'s' if count > 1 else ''} (one per {role}), "
            f"got {len(items)}"
        )
    return tuple(start_pose(f"{name}[{k}]", item, config) for k, item in enumerate(items))


def draw_team_starts(
    rng: np.random.Generator, n: int, m: int, config: GameConfig | None = None
) -> tuple[tuple[Pose, ...], tuple[Pose, ...]]:
    """Random legal starts of an ``n``v``m`` game, headings 0 [units, rad].

    Guards uniform on the whole arena, then each invader uniform on the arena, drawn again
    while it is inside the territory or within the capture distance of a guard: every draw is
    ``rng.random()``, in that order, so a seed fixes the starts.
    """
    c = config or GameConfig()
    guards = tuple(Pose(c.arena * rng.random(), c.arena * rng.random(), 0.0) for _ in range(m))
    invaders = []
    while len(invaders) < n:
        x, y = c.arena * rng.random(), c.arena * rng.random()
        if distance(x, y, c.territory_x, c.territory_y) <= c.territory_radius:
            continue
        if any(distance(x, y, g.x, g.y) <= c.capture_distance for g in guards):
            continue
        invaders.append(Pose(x, y, 0.0))
    return tuple(invaders), guards


# -- the rules, shared by both loops ----------------------------------------------------------


class TeamWorkspace(NamedTuple):
    """Scratch arrays of one team control step (compiled code does not allocate)."""

    pairs: np.ndarray
    """``float64[4, 8, 8]``, indexed ``[., g, i]``: the pairwise value ``V`` [units], the
    guard-invader distance [units], and ``P*`` x and y [units] of each pair (``M*`` and its
    value for the radius-aware teams)."""
    values: np.ndarray
    """``float64[8, 16]``: the assignment values ``W`` of guards (rows) against columns."""
    column_invader: np.ndarray
    """``int64[16]``: the invader of each assignment column."""
    target: np.ndarray
    """``int64[8]``: the invader each guard goes for this step."""
    assign: AssignmentWorkspace
    """The solver's scratch arrays."""


def new_team_workspace() -> TeamWorkspace:
    """A workspace for any team game up to 8v8."""
    k = MAX_PLAYERS
    return TeamWorkspace(
        np.zeros((4, k, k)),
        np.zeros((k, MAX_COLUMNS)),
        np.zeros(MAX_COLUMNS, dtype=np.int64),
        np.zeros(k, dtype=np.int64),
        new_assignment_workspace(MAX_COLUMNS),
    )


@register_jitable
def pair_tables(
    inv: np.ndarray,
    status: np.ndarray,
    grd: np.ndarray,
    p,
    ws: TeamWorkspace,
    radius_aware: bool = False,
) -> None:
    """Fill ``ws.pairs`` for every invader still playing against every guard.

    ``V[g, i] = |P*(I_i, G_g) - T|`` [units], ``P*`` of docs/rules.md §2 for that pair alone
    (0 when the invader reaches T first), the distance ``|G_g - I_i|`` [units] and ``P*``.
    ``radius_aware``: ``M*`` of §2 in place of ``P*`` (the capture radius counts), for the
    radius-aware teams. ``p`` is a :class:`sim.core.config.KernelParams`.
    """
    n, m = inv.shape[0], grd.shape[0]
    k = p.guard_speed / p.invader_speed
    r = p.capture_distance
    tx, ty = p.territory_x, p.territory_y
    for i in range(n):
        if status[i] != RUNNING:
            continue
        ix, iy = inv[i, 0], inv[i, 1]
        for g in range(m):
            gx, gy = grd[g, 0], grd[g, 1]
            if radius_aware:
                px, py = radius_aware_point(ix, iy, gx, gy, k, r, tx, ty)
            else:
                px, py = closest_interception_point(ix, iy, gx, gy, k, tx, ty)
            ws.pairs[0, g, i] = distance(px, py, tx, ty)
            ws.pairs[1, g, i] = distance(ix, iy, gx, gy)
            ws.pairs[2, g, i] = px
            ws.pairs[3, g, i] = py


@register_jitable
def constraining_guard(i: int, m: int, ws: TeamWorkspace) -> int:
    """``argmax_g V[g, i]``: ties to the nearest guard, then the lowest index (needs the tables)."""
    best = 0
    for g in range(1, m):
        v, vb = ws.pairs[0, g, i], ws.pairs[0, best, i]
        if v > vb or (v == vb and ws.pairs[1, g, i] < ws.pairs[1, best, i]):
            best = g
    return best


@register_jitable
def invader_headings(
    kind: int,
    inv: np.ndarray,
    status: np.ndarray,
    m: int,
    p,
    ws: TeamWorkspace,
    out: np.ndarray,
) -> None:
    """Desired heading [rad] of every invader still playing into ``out[i]`` (needs the tables).

    ``ne``: towards its ``P*`` against its most constraining guard (:func:`constraining_guard`),
    the pairwise Nash-equilibrium benchmark; ``ne-r`` the same on tables of ``M*``
    (:func:`pair_tables` with ``radius_aware``); ``straight``: towards the territory centre.
    """
    n = inv.shape[0]
    for i in range(n):
        if status[i] != RUNNING:
            continue
        if kind == INVADER_STRAIGHT:
            out[i] = heading_to(inv[i, 0], inv[i, 1], p.territory_x, p.territory_y)
        else:
            g = constraining_guard(i, m, ws)
            out[i] = heading_to(inv[i, 0], inv[i, 1], ws.pairs[2, g, i], ws.pairs[3, g, i])


@register_jitable
def assign_guards(n: int, status: np.ndarray, m: int, ws: TeamWorkspace) -> None:
    """The optimal guard team's assignment into ``ws.target[g]`` (needs the tables).

    Over the ``n'`` invaders still playing, each repeated ``c = ceil(M / n')`` times as
    columns in invader-index order, guards are assigned to distinct columns maximising the sum
    of ``W[g, col] = V[g, i] - 1e-6 |G_g - I_i|`` (:func:`sim.team.assignment.solve_assignment`).
    One invader playing, or one guard, is settled without the solver, as the solver would.
    """
    playing = 0
    last = -1
    for i in range(n):
        if status[i] == RUNNING:
            playing += 1
            last = i
    if playing == 1:  # every column is this invader: every guard goes for it
        for g in range(m):
            ws.target[g] = last
        return
    if m == 1:  # one row: the solver takes the largest value, the first column on ties
        best = -1
        best_w = -math.inf
        for i in range(n):
            if status[i] == RUNNING:
                w = ws.pairs[0, 0, i] - TIE_WEIGHT * ws.pairs[1, 0, i]
                if w > best_w:
                    best = i
                    best_w = w
        ws.target[0] = best
        return
    c = (m + playing - 1) // playing
    cols = 0
    for i in range(n):
        if status[i] != RUNNING:
            continue
        for _ in range(c):
            ws.column_invader[cols] = i
            cols += 1
    for g in range(m):
        for col in range(cols):
            i = ws.column_invader[col]
            ws.values[g, col] = ws.pairs[0, g, i] - TIE_WEIGHT * ws.pairs[1, g, i]
    solve_assignment(ws.values, m, cols, ws.assign)
    for g in range(m):
        ws.target[g] = ws.column_invader[assigned_column(ws.assign, g)]


@register_jitable
def nearest_invader(g: int, grd: np.ndarray, inv: np.ndarray, n: int, status: np.ndarray) -> int:
    """The invader still playing nearest guard ``g`` (lowest index on ties)."""
    best = -1
    best_d = math.inf
    for i in range(n):
        if status[i] != RUNNING:
            continue
        d = distance(grd[g, 0], grd[g, 1], inv[i, 0], inv[i, 1])
        if d < best_d:
            best = i
            best_d = d
    return best


@register_jitable
def guard_headings(
    kind: int,
    inv: np.ndarray,
    status: np.ndarray,
    grd: np.ndarray,
    ws: TeamWorkspace,
    out: np.ndarray,
) -> None:
    """Desired heading [rad] of every guard into ``out[g]``; its invader in ``ws.target[g]``.

    ``optimal``: towards ``P*`` of its pair with the invader :func:`assign_guards` gives it
    (needs the tables); ``optimal-r`` the same on tables of ``M*`` (:func:`pair_tables` with
    ``radius_aware``); ``irrational``: towards the nearest invader still playing.
    """
    n, m = inv.shape[0], grd.shape[0]
    if kind == GUARD_IRRATIONAL:
        for g in range(m):
            i = nearest_invader(g, grd, inv, n, status)
            ws.target[g] = i
            out[g] = heading_to(grd[g, 0], grd[g, 1], inv[i, 0], inv[i, 1])
        return
    assign_guards(n, status, m, ws)
    for g in range(m):
        i = ws.target[g]
        out[g] = heading_to(grd[g, 0], grd[g, 1], ws.pairs[2, g, i], ws.pairs[3, g, i])


@register_jitable
def guard_team_headings(
    kind: int,
    radius_tables: bool,
    inv: np.ndarray,
    status: np.ndarray,
    grd: np.ndarray,
    p,
    ws: TeamWorkspace,
    out: np.ndarray,
) -> None:
    """:func:`guard_headings` when ``ws`` holds tables the invaders chose from.

    ``radius_tables`` says whether they were filled with ``M*``: if this guard team uses the
    other kind (``optimal-r`` uses ``M*``, ``optimal`` ``P*``), they are filled again for it.
    """
    radius_aware = kind == GUARD_OPTIMAL_R
    if kind != GUARD_IRRATIONAL and radius_aware != radius_tables:
        pair_tables(inv, status, grd, p, ws, radius_aware)
    guard_headings(kind, inv, status, grd, ws, out)


@register_jitable
def team_headings(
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
    """Both benchmark teams' desired headings [rad] into ``head_i`` / ``head_g``, from one state.

    The pair tables are filled once when both teams use the same kind (``P*``, or ``M*`` for
    ``ne-r`` / ``optimal-r``), twice otherwise; ``straight`` invaders use none, so the tables are
    then filled as the guards use them.
    """
    m = grd.shape[0]
    radius_tables = invader_kind == INVADER_NE_R
    if invader_kind == INVADER_STRAIGHT:
        radius_tables = guard_kind == GUARD_OPTIMAL_R
    pair_tables(inv, status, grd, p, ws, radius_tables)
    invader_headings(invader_kind, inv, status, m, p, ws, head_i)
    guard_team_headings(guard_kind, radius_tables, inv, status, grd, p, ws, head_g)


@register_jitable
def steer_team(
    inv: np.ndarray,
    status: np.ndarray,
    grd: np.ndarray,
    head_i: np.ndarray,
    head_g: np.ndarray,
    p,
    w_i: np.ndarray,
    w_g: np.ndarray,
) -> None:
    """Every player's turn-rate command [rad/s] towards its desired heading.

    Into ``w_i`` / ``w_g`` (NaN for an invader that has finished), from the headings of
    ``inv`` / ``grd``.
    """
    n, m = inv.shape[0], grd.shape[0]
    for i in range(n):
        if status[i] == RUNNING:
            w_i[i] = steer(head_i[i], inv[i, 2], p.max_turn_rate, p.dt)
        else:
            w_i[i] = math.nan
    for g in range(m):
        w_g[g] = steer(head_g[g], grd[g, 2], p.max_turn_rate, p.dt)


@register_jitable
def move_team(
    inv: np.ndarray,
    status: np.ndarray,
    grd: np.ndarray,
    head_i: np.ndarray,
    head_g: np.ndarray,
    p,
    w_i: np.ndarray,
    w_g: np.ndarray,
) -> None:
    """Steer every player to its desired heading and advance it one Euler step, in place.

    The turn-rate commands [rad/s] go to ``w_i`` / ``w_g`` (NaN for an invader that has
    finished: it no longer moves). Every command is taken from the same state (§1).
    """
    n, m = inv.shape[0], grd.shape[0]
    steer_team(inv, status, grd, head_i, head_g, p, w_i, w_g)
    for i in range(n):
        if status[i] == RUNNING:
            x, y, phi = euler_step(
                inv[i, 0], inv[i, 1], inv[i, 2], p.invader_speed, w_i[i], p.dt, p.arena
            )
            inv[i, 0] = x
            inv[i, 1] = y
            inv[i, 2] = phi
    for g in range(m):
        x, y, phi = euler_step(
            grd[g, 0], grd[g, 1], grd[g, 2], p.guard_speed, w_g[g], p.dt, p.arena
        )
        grd[g, 0] = x
        grd[g, 1] = y
        grd[g, 2] = phi


@register_jitable
def invader_outcome(
    i: int, inv: np.ndarray, grd: np.ndarray, m: int, steps: int, p, touched: bool = False
) -> int:
    """Outcome code of invader ``i`` after ``steps`` control steps (docs/rules.md §6).

    ``captured`` if its body touches a guard's (``touched``: the robots' touch rule) or some
    guard's centre is within the capture distance; else ``reached`` if it is within the
    territory radius of T; else ``timeout`` at the time limit; else running.
    """
    ix, iy = inv[i, 0], inv[i, 1]
    captured = touched
    if not captured:
        for g in range(m):
            if distance(ix, iy, grd[g, 0], grd[g, 1]) <= p.capture_distance:
                captured = True
                break
    return outcome_given_capture(captured, ix, iy, steps, p)


@register_jitable
def update_outcomes(
    inv: np.ndarray,
    status: np.ndarray,
    finished: np.ndarray,
    grd: np.ndarray,
    steps: int,
    p,
    contact: np.ndarray | None = None,
) -> int:
    """Check every invader still playing, in index order; return how many still play.

    An invader that finishes gets its outcome in ``status[i]`` and ``steps`` in
    ``finished[i]``; from then on it stops where it is and every rule ignores it.
    ``contact`` (``bool[N]``, a team backend's :attr:`sim.team.backend.TeamObservation.contact`)
    marks the invaders whose bodies touch a guard's: a capture, under the robots' touch rule.
    ``None`` (the kinematic model, the compiled loop): no bodies, no touch.
    """
    n, m = inv.shape[0], grd.shape[0]
    playing = 0
    for i in range(n):
        if status[i] != RUNNING:
            continue
        if contact is None:
            code = invader_outcome(i, inv, grd, m, steps, p)
        else:
            code = invader_outcome(i, inv, grd, m, steps, p, contact[i])
        if code == RUNNING:
            playing += 1
        else:
            status[i] = code
            finished[i] = steps
    return playing


@register_jitable
def team_payoff(inv: np.ndarray, n: int, p) -> float:
    """The team payoff [units]: the mean of the invaders' distances to T (they minimise it)."""
    total = 0.0
    for i in range(n):
        total += payoff(inv[i, 0], inv[i, 1], p)
    return total / n


@register_jitable
def reached_count(status: np.ndarray, n: int) -> int:
    """How many invaders reached the territory [-]."""
    count = 0
    for i in range(n):
        if status[i] == REACHED:
            count += 1
    return count
