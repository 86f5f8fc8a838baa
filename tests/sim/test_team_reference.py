"""An independent plain-NumPy team game, written here from docs/rules.md §6, agrees with ours.

Nothing of ``sim`` is used but the constants of ``GameConfig``: its own Apollonius ``P*``, its
own steering, Euler step, border rule and termination, and the guards' assignment by brute
force over every injective map of guards to columns.
"""

import itertools
import math

import numpy as np
import pytest

from sim.config import GameConfig
from sim.team import TeamConfig, draw_team_starts
from sim.team_game import CompiledTeamGames

C = GameConfig()
T = np.array([C.territory_x, C.territory_y])
K = C.guard_speed / C.invader_speed


def p_star(a, b):
    """Closest point of the invader's Apollonius disk to T (T when T is inside)."""
    centre = (K * K * a - b) / (K * K - 1.0)
    radius = K * math.sqrt(float(np.sum((a - b) ** 2))) / (K * K - 1.0)
    gap = T - centre
    dist = math.sqrt(float(np.sum(gap**2)))
    if dist <= radius:
        return T.copy()
    return centre + gap * (radius / dist)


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


def reference_game(inv, grd, invaders, guards):
    inv = np.array(inv, dtype=float)
    grd = np.array(grd, dtype=float)
    n, m = len(inv), len(grd)
    outcome = ["running"] * n
    steps_at = [0] * n
    step = 0
    while "running" in outcome:
        live = [i for i in range(n) if outcome[i] == "running"]
        star = {(g, i): p_star(inv[i, :2], grd[g, :2]) for g in range(m) for i in live}
        value = {key: norm(pt - T) for key, pt in star.items()}
        gap = {(g, i): norm(grd[g, :2] - inv[i, :2]) for g in range(m) for i in live}
        want_i = {}
        for i in live:
            if invaders == "straight":
                aim = T
            else:  # most constraining guard: max V, then nearest, then lowest index
                g = min(range(m), key=lambda g: (-value[g, i], gap[g, i], g))
                aim = star[g, i]
            want_i[i] = math.atan2(aim[1] - inv[i, 1], aim[0] - inv[i, 0])
        want_g = []
        if guards == "irrational":
            for g in range(m):
                i = min(live, key=lambda i: (gap[g, i], i))
                want_g.append(math.atan2(inv[i, 1] - grd[g, 1], inv[i, 0] - grd[g, 0]))
        else:
            c = math.ceil(m / len(live))
            columns = [i for i in live for _ in range(c)]
            w = np.array([[value[g, i] - 1e-6 * gap[g, i] for i in columns] for g in range(m)])
            for g, col in enumerate(best_assignment(w)):
                aim = star[g, columns[col]]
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
