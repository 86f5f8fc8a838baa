"""The project's FQL training against a straightforward numba loop written from the same rules.

The baseline is one ``@njit`` function per simulation, as one would write it from
docs/rules.md §1-3 without the project's structure: dense memberships of each input, the
firing rules found by nested loops, epsilon-greedy choice with ``rng.random()`` per rule,
eq. (4)-(9), the same steering, kinematics, guard and rules (the project's jitable helpers).
It makes the same random draws in kind, not in order, so its numbers differ from the
project's; its mean final payoff is printed beside the project's as a check that it plays
the same game. Both run the paper's study (10 runs x 400 epochs per guard) on all cores;
printed: wall time of each, both guards, and the ratio.

    python scripts/bench/simple_loop.py [--runs 10] [--epochs 400]
"""

from __future__ import annotations

import argparse
import math
import os
import time
from concurrent.futures import ThreadPoolExecutor

import numpy as np
from numba import njit  # not cached: the tests load this file under another module name

from learning.cli.common import positive_int, script_parser
from learning.fuzzy import default_rule_base
from learning.train.config import TrainingConfig
from learning.train.run import run_training
from sim.core.config import GameConfig
from sim.core.inputs import position_reward
from sim.core.kinematics import euler_step, steer
from sim.core.policies import GUARDS, guard_heading
from sim.core.rules import RUNNING, outcome_after_step, payoff
from sim.util.jit import activate

# The project's helpers called below are registered with numba only once compiled code is in
# use; this loop is compiled by numba directly, so it brings them in first.
activate()


@njit(nogil=True)
def _memberships(x, centres, out):
    n = centres.shape[0]
    x = min(max(x, centres[0]), centres[n - 1])
    for k in range(n):
        out[k] = 0.0
        if k > 0 and centres[k - 1] <= x <= centres[k]:
            out[k] = (x - centres[k - 1]) / (centres[k] - centres[k - 1])
        if k < n - 1 and centres[k] <= x <= centres[k + 1]:
            out[k] = max(out[k], (centres[k + 1] - x) / (centres[k + 1] - centres[k]))


@njit(nogil=True)
def _fire(p, ix, iy, gx, gy, tc, dc, mt, m1, m2, idx, w):
    """The firing rules at this state: indices and unnormalised strengths; ``(n, total)``."""
    theta = math.atan2(p.territory_y - iy, p.territory_x - ix)
    if theta < 0.0:
        theta += 2.0 * math.pi
    _memberships(theta, tc, mt)
    _memberships(gx - ix, dc, m1)
    _memberships(gy - iy, dc, m2)
    nd = dc.shape[0]
    n, total = 0, 0.0
    for a in range(tc.shape[0]):
        for b in range(nd):
            for c in range(nd):
                s = mt[a] * m1[b] * m2[c]
                if s > 0.0:
                    idx[n], w[n] = (a * nd + b) * nd + c, s
                    total += s
                    n += 1
    return n, total


@njit(nogil=True)
def _game(p, guard, start, q, tc, dc, actions, alpha, gamma, epsilon, rng):
    ix, iy, iphi, gx, gy, gphi = start[0], start[1], 0.0, start[2], start[3], 0.0
    mt, m1, m2 = np.zeros(tc.shape[0]), np.zeros(dc.shape[0]), np.zeros(dc.shape[0])
    idx, idx_next = np.zeros(8, dtype=np.int64), np.zeros(8, dtype=np.int64)
    w, w_next = np.zeros(8), np.zeros(8)
    act = np.zeros(8, dtype=np.int64)
    na = actions.shape[0]
    code, steps = RUNNING, 0
    while code == RUNNING:
        n, total = _fire(p, ix, iy, gx, gy, tc, dc, mt, m1, m2, idx, w)
        u, q_taken = 0.0, 0.0
        for k in range(n):
            w[k] /= total
            if rng.random() < epsilon:
                act[k] = int(rng.random() * na)
            else:
                best = 0
                for a in range(1, na):
                    if q[idx[k], a] > q[idx[k], best]:
                        best = a
                act[k] = best
            u += w[k] * actions[act[k]]
            q_taken += w[k] * q[idx[k], act[k]]
        w_i = steer(u, iphi, p.max_turn_rate, p.dt)
        w_g = steer(guard_heading(guard, ix, iy, gx, gy, p), gphi, p.max_turn_rate, p.dt)
        nix, niy, niphi = euler_step(ix, iy, iphi, p.invader_speed, w_i, p.dt, p.arena)
        ngx, ngy, ngphi = euler_step(gx, gy, gphi, p.guard_speed, w_g, p.dt, p.arena)
        steps += 1
        code = outcome_after_step(nix, niy, ngx, ngy, steps, False, p)
        if alpha > 0.0:
            r = position_reward(
                ix, iy, gx, gy, nix, niy, ngx, ngy, p.territory_x, p.territory_y, 2.0, 1.0
            )
            q_next = 0.0
            if code == RUNNING:  # greedy value of the new state (eq. 7)
                m, tot = _fire(p, nix, niy, ngx, ngy, tc, dc, mt, m1, m2, idx_next, w_next)
                val = 0.0
                for k in range(m):
                    val += w_next[k] * q[idx_next[k]].max()
                q_next = val / tot
            td = r + gamma * q_next - q_taken
            for k in range(n):
                q[idx[k], act[k]] += alpha * td * w[k]
        ix, iy, iphi, gx, gy, gphi = nix, niy, niphi, ngx, ngy, ngphi
    return payoff(ix, iy, p), steps


@njit(nogil=True)
def simulate(p, guard, epochs, tc, dc, actions, seed_rng):
    """One simulation of the paper's study: ``(final test payoff, control steps)``."""
    q = np.zeros((tc.shape[0] * dc.shape[0] ** 2, actions.shape[0]))
    start = np.zeros(4)
    steps = 0
    value = 0.0
    for j in range(epochs):
        start[0] = 6.0 + 4.0 * seed_rng.random()
        start[1] = 6.0 + 9.0 * seed_rng.random()
        start[2] = 10.0 * seed_rng.random()
        start[3] = 20.0 + 10.0 * seed_rng.random()
        a, g, e = 0.1 * 0.99**j, 0.9 * 0.92**j, 0.3 * 0.95**j
        steps += _game(p, guard, start, q, tc, dc, actions, a, g, e, seed_rng)[1]
        test = np.array([5.0, 5.0, 5.0, 25.0])
        value, n = _game(p, guard, test, q, tc, dc, actions, 0.0, 0.0, 0.0, seed_rng)
        steps += n
    return value, steps


def simple_study(guard: str, runs: int, epochs: int, seed: int) -> tuple[float, int]:
    """The baseline's study on all cores (threads: it releases the GIL); mean final payoff."""
    p = GameConfig().kernel()
    rb = default_rule_base()
    seeds = np.random.SeedSequence(seed).spawn(runs)

    def one(s):
        return simulate(
            p, GUARDS[guard], epochs, rb.theta_centres, rb.d_centres, rb.actions,
            np.random.default_rng(s),
        )  # fmt: skip

    with ThreadPoolExecutor(os.cpu_count() or 1) as pool:
        results = list(pool.map(one, seeds))
    return float(np.mean([v for v, _ in results])), sum(n for _, n in results)


def build_parser() -> argparse.ArgumentParser:
    parser = script_parser(__doc__)
    parser.add_argument(
        "--runs", type=positive_int, default=10, help="simulations per guard, in both loops"
    )
    parser.add_argument(
        "--epochs", type=positive_int, default=400, help="epochs per simulation, in both loops"
    )
    return parser


def run(runs: int = 10, epochs: int = 400) -> dict:
    """Both guards' study in both loops (compiled code loaded first); return the figures."""
    simple_study("optimal", 1, 1, 0)  # compile (or load the cache) outside the timing
    run_training(TrainingConfig(guard="optimal", runs=1, epochs=1))
    rows = []
    for guard in ("optimal", "irrational"):
        t = time.perf_counter()
        mean, steps = simple_study(guard, runs, epochs, 0)
        simple_s = time.perf_counter() - t
        t = time.perf_counter()
        result = run_training(TrainingConfig(guard=guard, runs=runs, epochs=epochs))
        ours_s = time.perf_counter() - t
        ours_steps = sum(s.steps for s in result.simulations)
        rows.append((guard, simple_s, mean, steps, ours_s, result.final_payoffs.mean(), ours_steps))
    simple = sum(r[1] for r in rows)
    ours = sum(r[4] for r in rows)
    return {"rows": rows, "simple_s": simple, "ours_s": ours, "ratio": ours / simple}


def main(argv: list[str] | None = None) -> None:
    args = build_parser().parse_args(argv)
    figures = run(args.runs, args.epochs)
    print(
        f"paper study, {args.runs} runs x {args.epochs} epochs per guard, {os.cpu_count()} threads"
    )
    for guard, ss, sm, sn, os_, om, on in figures["rows"]:
        print(
            f"  vs {guard:<10s} simple loop {ss:6.2f} s ({sn / ss:,.0f} steps/s, final {sm:.3f})"
            f"   territory's loop {os_:6.2f} s ({on / os_:,.0f} steps/s, final {om:.3f})"
        )
    simple, ours = figures["simple_s"], figures["ours_s"]
    print(f"  both guards: simple loop {simple:.2f} s, territory's loop {ours:.2f} s")
    print(
        f"  ratio territory / simple: {ours / simple:.2f} x (below 1: faster than the simple loop)"
    )


if __name__ == "__main__":
    main()
