"""An independent plain-NumPy team game, written here from docs/rules.md §6, agrees with ours.

Nothing of ``sim`` is used but the constants of ``GameConfig``: its own Apollonius ``P*``, its
own radius-aware ``M*`` (found another way than ours: along the boundary of the safe set as the
meeting points of the circles ``|A M| = s`` and ``|B M| = k s + r``, the closest to T by a root
of the derivative), its own steering, Euler step, border rule and termination, and the guards'
assignment by brute force over every injective map of guards to columns.
"""

import itertools
import math

import numpy as np
import pytest
from scipy.optimize import brentq

from sim.core.config import GameConfig
from sim.team.game import CompiledTeamGames
from sim.team.rules import TeamConfig, draw_team_starts

C = GameConfig()
T = np.array([C.territory_x, C.territory_y])
K = C.guard_speed / C.invader_speed
R = C.capture_distance


def p_star(a, b):
    """Closest point of the invader's Apollonius disk to T (T when T is inside)."""
    centre = (K * K * a - b) / (K * K - 1.0)
    radius = K * math.sqrt(float(np.sum((a - b) ** 2))) / (K * K - 1.0)
    gap = T - centre
    dist = math.sqrt(float(np.sum(gap**2)))
    if dist <= radius:
        return T.copy()
    return centre + gap * (radius / dist)


def m_star(a, b, grid=257):
    """The safe point closest to T when the capture radius counts (T when T is safe).

    The invader at ``a`` reaches ``M`` safely when ``K |a M| + R <= |b M|``. The boundary of
    that set, parametrised by ``s = |a M|`` from ``(d - R) / (K + 1)`` (between the players) to
    ``(d - R) / (K - 1)`` (beyond the invader), is where the circles ``|a M| = s`` and
    ``|b M| = K s + R`` meet: two branches, one each side of the line ``a b``. On each, the
    grid point nearest T, then the root of ``d/ds |M(s) - T|^2`` beside it.
    """
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    if norm(b - T) - K * norm(a - T) >= R:
        return T.copy()
    d = norm(b - a)
    u = (b - a) / d
    v = np.array([-u[1], u[0]])
    s0, s1 = (d - R) / (K + 1.0), (d - R) / (K - 1.0)

    def along_and_height(s):
        along = (s * s - (K * s + R) ** 2 + d * d) / (2.0 * d)
        return along, np.sqrt(np.maximum(s * s - along * along, 0.0))

    def point(s, side):
        along, height = along_and_height(s)
        return a + along * u + side * height * v

    def slope(s, side):
        along, height = along_and_height(s)
        d_along = (s - K * (K * s + R)) / d
        d_height = (s - along * d_along) / height
        return float(np.dot(point(s, side) - T, d_along * u + side * d_height * v))

    s = np.linspace(s0, s1, grid)
    along, height = along_and_height(s)
    best = None
    for side in (1.0, -1.0):
        pts = a + along[:, None] * u + side * height[:, None] * v
        k = int(np.argmin(np.hypot(pts[:, 0] - T[0], pts[:, 1] - T[1])))
        margin = 1e-9 * (s1 - s0)  # off the ends, where the height's slope is infinite
        lo, hi = s[max(k - 1, 0)] + margin, s[min(k + 1, grid - 1)] - margin
        if slope(lo, side) < 0.0 < slope(hi, side):
            found = point(brentq(slope, lo, hi, args=(side,), xtol=1e-15, rtol=1e-15), side)
        else:  # the closest point is an end of the branch
            found = pts[k]
        if best is None or norm(found - T) < norm(best - T):
            best = found
    return best


def norm(v):
    return math.sqrt(float(np.sum(np.asarray(v) ** 2)))


def turn(desired, phi):
    err = math.remainder(desired - phi, 2.0 * math.pi)  # into [-pi, pi]
    band = 0.5 * C.max_turn_rate * C.dt
    return C.max_turn_rate if err > band else -C.max_turn_rate if err < -band else 0.0


def best_assignment(w):
    """Guard g -> column, maximising the total, by brute force."""
    rows, cols = w.shape
    return max(
        itertools.permutations(range(cols), rows),
        key=lambda cs: sum(w[g, c] for g, c in enumerate(cs)),
    )


def pair_points(inv, grd, live, radius):
    """Each live pair's ``P*`` (or ``M*`` when ``radius``) and its value ``|. - T|``."""
    point = m_star if radius else p_star
    star = {(g, i): point(inv[i, :2], grd[g, :2]) for g in range(len(grd)) for i in live}
    return star, {key: norm(pt - T) for key, pt in star.items()}


def constraining(i, m, value, gap):
    """Max V, then nearest, then lowest index."""
    return min(range(m), key=lambda g: (-value[g, i], gap[g, i], g))


def assignment(m, live, value, gap):
    """Guard g -> its invader: columns of ceil(M / n) copies each, brute-force best total."""
    c = math.ceil(m / len(live))
    columns = [i for i in live for _ in range(c)]
    w = np.array([[value[g, i] - 1e-6 * gap[g, i] for i in columns] for g in range(m)])
    return [columns[col] for col in best_assignment(w)]


def reference_game(inv, grd, invaders, guards):
    inv = np.array(inv, dtype=float)
    grd = np.array(grd, dtype=float)
    n, m = len(inv), len(grd)
    outcome = ["running"] * n
    steps_at = [0] * n
    step = 0
    while "running" in outcome:
        live = [i for i in range(n) if outcome[i] == "running"]
        star, value = pair_points(inv, grd, live, invaders == "ne-r")
        gap = {(g, i): norm(grd[g, :2] - inv[i, :2]) for g in range(m) for i in live}
        want_i = {}
        for i in live:
            if invaders == "straight":
                aim = T
            else:
                aim = star[constraining(i, m, value, gap), i]
            want_i[i] = math.atan2(aim[1] - inv[i, 1], aim[0] - inv[i, 0])
        want_g = []
        if guards == "irrational":
            for g in range(m):
                i = min(live, key=lambda i: (gap[g, i], i))
                want_g.append(math.atan2(inv[i, 1] - grd[g, 1], inv[i, 0] - grd[g, 0]))
        else:
            if (guards == "optimal-r") != (invaders == "ne-r"):
                star, value = pair_points(inv, grd, live, guards == "optimal-r")
            for g, i in enumerate(assignment(m, live, value, gap)):
                aim = star[g, i]
                want_g.append(math.atan2(aim[1] - grd[g, 1], aim[0] - grd[g, 0]))
        w_i = {i: turn(want_i[i], inv[i, 2]) for i in live}
        w_g = [turn(want_g[g], grd[g, 2]) for g in range(m)]
        for team, speed, rows, omegas in ((inv, C.invader_speed, live, w_i), (grd, C.guard_speed,
                                          range(m), dict(enumerate(w_g)))):  # fmt: skip
            for r in rows:
                x, y, phi = team[r]
                nx, ny = x + C.dt * speed * math.cos(phi), y + C.dt * speed * math.sin(phi)
                if not (0.0 <= nx <= C.arena and 0.0 <= ny <= C.arena):
                    nx, ny = x, y
                team[r] = (nx, ny, phi + C.dt * omegas[r])
        step += 1
        for i in live:
            if any(norm(inv[i, :2] - grd[g, :2]) <= C.capture_distance for g in range(m)):
                outcome[i] = "captured"
            elif norm(inv[i, :2] - T) <= C.territory_radius:
                outcome[i] = "reached"
            elif step >= C.max_steps:
                outcome[i] = "timeout"
            if outcome[i] != "running":
                steps_at[i] = step
    payoffs = [norm(inv[i, :2] - T) for i in range(n)]
    return outcome, payoffs, steps_at


@pytest.mark.parametrize("shape", [(2, 1), (1, 2), (2, 2), (3, 2), (2, 3)])
@pytest.mark.parametrize(("invaders", "guards"), [("ne", "optimal"), ("ne", "irrational")])
def test_an_independent_implementation_agrees(shape, invaders, guards):
    n, m = shape
    games = CompiledTeamGames(C)
    seen = set()
    for seed in range(3):
        rng = np.random.default_rng(1000 + 10 * n + m + seed)
        inv, grd = draw_team_starts(rng, n, m, C)
        inv = [(x, y, rng.uniform(-math.pi, math.pi)) for x, y, _ in inv]
        ours = games.play(TeamConfig(f"{n}v{m}", inv, grd), invaders, guards)
        outcome, payoffs, steps_at = reference_game(inv, grd, invaders, guards)
        assert list(ours.outcomes) == outcome
        assert list(ours.invader_steps) == steps_at
        assert np.allclose(ours.payoffs, payoffs, rtol=0.0, atol=1e-9)
        assert ours.team_payoff == pytest.approx(np.mean(payoffs), abs=1e-9)
        seen.update(outcome)
    assert "captured" in seen


def test_the_radius_aware_pairwise_values_and_assignment_agree():
    """Ours (``sim.team.rules`` on ``M*``) against the reference, state by state, random starts."""
    from sim.core.rules import RUNNING
    from sim.team.rules import assign_guards, constraining_guard, new_team_workspace, pair_tables

    p = C.kernel()
    ws = new_team_workspace()
    rng = np.random.default_rng(2024)
    moved = pairs = 0
    for n, m in [(1, 1), (2, 1), (1, 2), (2, 2), (3, 2), (2, 3), (3, 3), (4, 3)] * 3:
        inv, grd = draw_team_starts(rng, n, m, C)
        inv, grd = np.array(inv), np.array(grd)
        status = np.full(n, RUNNING, dtype=np.int64)
        live = list(range(n))
        star, value = pair_points(inv, grd, live, radius=True)
        _, paper_value = pair_points(inv, grd, live, radius=False)
        gap = {(g, i): norm(grd[g, :2] - inv[i, :2]) for g in range(m) for i in live}
        pair_tables(inv, status, grd, p, ws, True)
        for g, i in star:
            assert ws.pairs[0, g, i] == pytest.approx(value[g, i], rel=0.0, abs=1e-9)
            assert ws.pairs[1, g, i] == pytest.approx(gap[g, i], rel=0.0, abs=1e-12)
            assert norm(ws.pairs[2:, g, i] - star[g, i]) < 1e-6
            # The capture radius only shrinks the invader's safe set: M* is no nearer T.
            assert value[g, i] >= paper_value[g, i] - 1e-12
            moved += value[g, i] > paper_value[g, i] + 1e-3
            pairs += 1
        for i in live:
            assert constraining_guard(i, m, ws) == constraining(i, m, value, gap)
        assign_guards(n, status, m, ws)
        assert list(ws.target[:m]) == assignment(m, live, value, gap)
    assert moved > pairs // 4  # M* differs from P* in many pairs: the test can tell them apart


@pytest.mark.parametrize("shape", [(2, 1), (1, 2), (2, 2), (3, 2)])
@pytest.mark.parametrize(
    ("invaders", "guards"), [("ne-r", "optimal-r"), ("ne", "optimal-r"), ("ne-r", "optimal")]
)
def test_an_independent_implementation_agrees_radius_aware(shape, invaders, guards):
    n, m = shape
    games = CompiledTeamGames(C)
    rng = np.random.default_rng(3000 + 10 * n + m)
    inv, grd = draw_team_starts(rng, n, m, C)
    inv = [(x, y, rng.uniform(-math.pi, math.pi)) for x, y, _ in inv]
    ours = games.play(TeamConfig(f"{n}v{m}", inv, grd), invaders, guards)
    outcome, payoffs, steps_at = reference_game(inv, grd, invaders, guards)
    assert list(ours.outcomes) == outcome
    assert list(ours.invader_steps) == steps_at
    # M* is found numerically by both, to well under 1e-6 units: the paths agree that closely.
    assert np.allclose(ours.payoffs, payoffs, rtol=0.0, atol=1e-6)
