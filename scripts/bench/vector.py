"""The batched game beside VMAS: env-steps and agent-steps per second, random actions, CPU.

In one process, for ``B`` = 1, 64, 1,024 and 4,096 games: VMAS's ``simple_tag`` (4 agents: 3
adversaries, 1 good agent, 2 obstacles; torch's CPU path, ``--threads`` torch threads) and this
project's batched 2v2 game (4 agents, both sides learning, :func:`sim.make_batch`, ``--threads``
worker threads), each stepped with uniform random continuous actions drawn before timing. The
rates are the best of ``--rounds`` alternating rounds of ``--seconds`` each (the machine's
speed drifts). Then the batch against this project's single Gymnasium env stepped in Python
(1v1 invader against the optimal guard, the same random actions): env-steps per second and the
ratio; and the robots' vector env (the physics backend, one worker process per game) with two
workers beside one; and, on one core, the 2v2 batch's time per env-step beside the
floating-point work of one env-step alone (:func:`arithmetic_floor`: how near its arithmetic
the loop runs). ``--json`` ends with one line for the 4,096-env row:
``{"envs": 4096, "agent_steps_per_s": ..., "vmas_agent_steps_per_s": ..., "ratio": ...}``.
Without VMAS installed (``pip install .[marl]``) its columns read ``-``.

    python scripts/bench/vector.py [--seconds 2] [--rounds 3] [--threads 2] [--json] [--no-robots]
"""

from __future__ import annotations

import argparse
import json
import math
import os
import time
from collections.abc import Callable

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numpy as np

from learning.cli.common import positive_int, script_parser
from sim.envs.vector import make_batch

ENVS = (1, 64, 1024, 4096)
"""Batch sizes of the table [-]."""
AGENTS = 4
"""Agents of both games [-]."""


def rate(step: Callable[[int], None], seconds: float) -> float:
    """Calls of ``step(k)`` per second over at least ``seconds`` [1/s]."""
    step(0)  # warm up (compilation, first allocation)
    calls = 0
    start = time.perf_counter()
    while True:
        step(calls)
        calls += 1
        elapsed = time.perf_counter() - start
        if elapsed >= seconds:
            return calls / elapsed


def project_stepper(envs: int, threads: int) -> Callable[[int], None]:
    """One step of the 2v2 batch, both sides learning, with pre-drawn random actions."""
    batch = make_batch(envs, teams="2v2", learn="both", starts="arena", seed=0, threads=threads)
    batch.reset()
    rng = np.random.default_rng(1)
    actions = [rng.uniform(-1, 1, (envs, AGENTS)).astype(np.float32) for _ in range(8)]
    return lambda k: batch.step(actions[k % 8])


def vmas_stepper(envs: int, threads: int) -> Callable[[int], None] | None:
    """One step of VMAS simple_tag with pre-drawn random actions, or None without VMAS."""
    try:
        import torch
        import vmas
    except ImportError:
        return None
    torch.set_num_threads(threads)
    env = vmas.make_env("simple_tag", num_envs=envs, device="cpu", continuous_actions=True, seed=0)
    env.reset()
    assert len(env.agents) == AGENTS
    actions = [[env.get_random_action(agent) for agent in env.agents] for _ in range(8)]

    def step(k: int) -> None:
        with torch.no_grad():
            env.step(actions[k % 8])

    return step


def single_env_stepper() -> Callable[[int], None]:
    """One step of the Gymnasium env in Python (1v1, optimal guard), reset when it ends."""
    from sim.envs.gymnasium import GuardingTerritoryEnv

    env = GuardingTerritoryEnv(
        action="continuous", action_scale="unit", dtype="float32", start="random"
    )
    env.reset(seed=0)
    rng = np.random.default_rng(1)
    actions = rng.uniform(-1, 1, (1024, 1)).astype(np.float32)

    def step(k: int) -> None:
        _, _, terminated, truncated, _ = env.step(actions[k % 1024])
        if terminated or truncated:
            env.reset()

    return step


def physics_rate(workers: int, seconds: float) -> float:
    """Env-steps per second of the robots' vector env with ``workers`` worker processes."""
    import gymnasium

    import sim.envs.gymnasium  # noqa: F401  (registers the env)

    envs = gymnasium.make_vec(
        "GuardingTerritory-v0", num_envs=workers, vectorization_mode="vector_entry_point",
        backend="physics", start="random", action="continuous", action_scale="unit",
        dtype="float32",
    )  # fmt: skip
    envs.reset(seed=0)
    envs.action_space.seed(0)
    actions = [envs.action_space.sample() for _ in range(8)]
    try:
        return rate(lambda k: envs.step(actions[k % 8]), seconds) * workers
    finally:
        envs.close()


def run(
    envs: tuple[int, ...] = ENVS,
    seconds: float = 2.0,
    rounds: int = 3,
    threads: int = 2,
    physics: bool = True,
    floor_reps: int = 1_000_000,
) -> dict:
    """Every figure of the benchmark (see the module docstring)."""
    rows = []
    for b in envs:
        ours, theirs = project_stepper(b, threads), vmas_stepper(b, threads)
        best_ours = best_theirs = 0.0
        for _ in range(rounds):
            best_ours = max(best_ours, rate(ours, seconds) * b)
            if theirs is not None:
                best_theirs = max(best_theirs, rate(theirs, seconds) * b)
        rows.append(
            {
                "envs": b,
                "env_steps_per_s": best_ours,
                "agent_steps_per_s": AGENTS * best_ours,
                "vmas_env_steps_per_s": best_theirs or None,
                "vmas_agent_steps_per_s": AGENTS * best_theirs or None,
                "ratio": best_ours / best_theirs if best_theirs else None,
            }
        )
    single = max(rate(single_env_stepper(), seconds) for _ in range(rounds))
    batch_1v1 = 0.0
    largest = max(envs)
    stepper = one_v_one_stepper(largest, threads)
    for _ in range(rounds):
        batch_1v1 = max(batch_1v1, rate(stepper, seconds) * largest)
    one_core = project_stepper(largest, 1)
    per_step_ns = 1e9 / (max(rate(one_core, seconds) for _ in range(rounds)) * largest)
    independent, chained = arithmetic_floor(floor_reps)
    robots = {}
    if physics:
        for workers in (1, 2):
            robots[workers] = max(physics_rate(workers, seconds) for _ in range(rounds))
    return {
        "robots_env_steps_per_s": {str(k): v for k, v in robots.items()},
        "robots_two_over_one": robots[2] / robots[1] if robots else None,
        "rows": rows,
        "single_env_steps_per_s": single,
        "batch_1v1_envs": largest,
        "batch_1v1_env_steps_per_s": batch_1v1,
        "batch_vs_single": batch_1v1 / single,
        "batch_2v2_ns_per_env_step_one_core": per_step_ns,
        "arithmetic_ns_per_env_step": {"independent": independent, "chained": chained},
        "threads": threads,
        "load_average": os.getloadavg()[0],
    }


def one_v_one_stepper(envs: int, threads: int) -> Callable[[int], None]:
    """One step of the 1v1 batch (invader learning, optimal guard), random unit actions."""
    batch = make_batch(envs, learn="invader", guard="optimal", seed=0, threads=threads)
    batch.reset()
    rng = np.random.default_rng(1)
    actions = [rng.uniform(-1, 1, (envs, 1)).astype(np.float32) for _ in range(8)]
    return lambda k: batch.step(actions[k % 8])


def arithmetic_floor(reps: int = 1_000_000) -> tuple[float, float]:
    """The floating-point work of one 2v2 env-step alone, on one core [ns]: best of 5.

    One env-step of the batch (both sides learning, ``hold=1``) evaluates 8 sines and cosines
    (four Euler steps), 4 ``atan2`` (four observations), 36 square roots (the rules' distances,
    both rewards, four ``P*`` pair entries, the guards' nearest invaders) and about 18
    divisions (the pair tables). Returns ``(independent, chained)``: the same operations on
    varied data with no dependence between them (the processor overlaps them: a floor no loop
    can beat), and as one dependent chain (no overlap).
    """
    import numba

    def build(chained: bool):
        # ``chained`` is frozen into the compiled loop, so the branch below goes at compile time
        # and the independent variant carries no dependence on ``s``.
        def body(x: np.ndarray, reps: int) -> float:
            acc = 0.0
            for r in range(reps):
                b = x[r % x.shape[0]]
                s = 0.0
                for k in range(4):
                    d = s * 1e-30 if chained else 0.0
                    s += math.cos(b[k] + d) + math.sin(b[k + 4] + d)
                for k in range(4):
                    d = s * 1e-30 if chained else 0.0
                    s += math.atan2(b[k] + d, b[k + 8])
                for k in range(36):
                    d = s * 1e-30 if chained else 0.0
                    s += math.sqrt(b[k % 12] * b[k % 12] + b[(k + 3) % 12] + d)
                for k in range(18):
                    d = s * 1e-30 if chained else 0.0
                    s += b[k % 12] / (b[(k + 5) % 12] + 1.0 + d)
                acc += s
            return acc

        return numba.njit(body)

    x = np.random.default_rng(0).uniform(1.0, 30.0, (4096, 12))
    floors = []
    for chained in (False, True):
        kernel = build(chained)
        kernel(x, 10)
        best = math.inf
        for _ in range(5):
            start = time.perf_counter()
            kernel(x, reps)
            best = min(best, (time.perf_counter() - start) / reps)
        floors.append(best * 1e9)
    return floors[0], floors[1]


def _fmt(value: float | None, scale: float = 1e3, unit: str = "k") -> str:
    return "-" if value is None else f"{value / scale:,.1f} {unit}"


def table(figures: dict) -> str:
    """The side-by-side table as aligned text."""
    head = (
        f"{'envs':>6}  {'ours env-steps/s':>17}  {'ours agent-steps/s':>19}  "
        f"{'VMAS env-steps/s':>17}  {'VMAS agent-steps/s':>19}  {'ratio':>7}"
    )
    lines = [head, "-" * len(head)]
    for r in figures["rows"]:
        ratio = "-" if r["ratio"] is None else f"{r['ratio']:.1f}x"
        lines.append(
            f"{r['envs']:>6}  {_fmt(r['env_steps_per_s']):>17}  "
            f"{_fmt(r['agent_steps_per_s']):>19}  {_fmt(r['vmas_env_steps_per_s']):>17}  "
            f"{_fmt(r['vmas_agent_steps_per_s']):>19}  {ratio:>7}"
        )
    lines.append(
        f"single Gymnasium env in Python (1v1): {figures['single_env_steps_per_s']:,.0f} "
        f"env-steps/s; the 1v1 batch of {figures['batch_1v1_envs']:,}: "
        f"{figures['batch_1v1_env_steps_per_s']:,.0f} env-steps/s, "
        f"{figures['batch_vs_single']:.0f}x"
    )
    floor = figures["arithmetic_ns_per_env_step"]
    lines.append(
        f"one core, the 2v2 batch of {figures['batch_1v1_envs']:,}: "
        f"{figures['batch_2v2_ns_per_env_step_one_core']:,.0f} ns an env-step; its arithmetic "
        f"alone: {floor['independent']:,.0f} ns overlapped, {floor['chained']:,.0f} ns chained"
    )
    robots = figures["robots_env_steps_per_s"]
    if robots:
        lines.append(
            f"the robots' vector env: 1 worker {robots['1']:,.0f} env-steps/s, 2 workers "
            f"{robots['2']:,.0f} env-steps/s, {figures['robots_two_over_one']:.2f}x"
        )
    lines.append(
        f"threads: {figures['threads']}; load average at the end: {figures['load_average']:.2f}"
    )
    return "\n".join(lines)


def build_parser() -> argparse.ArgumentParser:
    parser = script_parser(__doc__)
    parser.add_argument("--seconds", type=float, default=2.0, help="per round and rate [s]")
    parser.add_argument("--rounds", type=positive_int, default=3, help="alternating rounds")
    parser.add_argument("--threads", type=positive_int, default=2, help="threads of each side")
    parser.add_argument("--json", action="store_true", help="end with the 4,096-env JSON line")
    parser.add_argument("--no-robots", action="store_true", help="skip the robots' vector env")
    return parser


def main(argv: list[str] | None = None) -> None:
    args = build_parser().parse_args(argv)
    figures = run(
        seconds=args.seconds, rounds=args.rounds, threads=args.threads, physics=not args.no_robots
    )
    print(table(figures))
    if args.json:
        last = figures["rows"][-1]
        keys = ("envs", "agent_steps_per_s", "vmas_agent_steps_per_s", "ratio")
        print(json.dumps({k: last[k] for k in keys}))


if __name__ == "__main__":
    main()
