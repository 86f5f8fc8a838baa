"""Speed of a full physics game: real-time factor and cost over bare physics stepping.

One game: the FQL invader (greedy, a Q-table trained in 100 quick kinematic games) against the
optimal guard from the paper's test start, on the physics backend with its default parameters
(tracker noise and latency, start jitter, both wheel controllers), through
:func:`sim.core.game.play_game`. Then the same world is restored and the game's recorded
commands are replayed with only ``stepSimulation`` timed (the same substeps, the same
contacts: the replay is bit-identical). Prints the real-time factor (game time / wall time)
and the ratio of the game's cost to the bare stepping. Targets on one core: RTF >= 50,
ratio <= 1.25.

``--engine mujoco`` compares the engines instead: the same game (the same table, seed, start
jitter and tracker noise draws) on the PyBullet robots and on the MuJoCo robots, each with its
calibrated drive, in alternating pairs; prints each engine's real-time factor and the ratio
MuJoCo / PyBullet (the median over the pairs). Target: >= 2.

``--learning`` lets the invader learn during the game (the learning factors of an online
session's first game, eq. 13) instead of playing greedily: the cost of an online game.

    python scripts/bench/physics.py [--games 3] [--seed 0] [--profile] [--substeps N] [--learning]
    python scripts/bench/physics.py --engine mujoco [--games 3]
"""

from __future__ import annotations

import argparse
import cProfile
import os
import pstats
import time
from dataclasses import replace

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numpy as np

from learning.cli.common import non_negative_int, positive_int, script_parser
from learning.fql import FQLConfig, FQLInvader
from learning.fuzzy import default_rule_base
from learning.kernels.pair import CompiledGames
from sim.core.config import GameConfig
from sim.core.game import play_game
from sim.core.policies import GUARD_OPTIMAL, INVADER_FQL, Guard, Pose
from sim.physics import PhysicsBackend, PhysicsParams, TrackerParams

I0, G0 = Pose(5.0, 5.0, 0.0), Pose(5.0, 25.0, 0.0)


def train_q_table(games: int, rng: np.random.Generator, config: GameConfig) -> np.ndarray:
    """A Q-table from ``games`` kinematic training games vs the optimal guard (docs/rules.md §3)."""
    rule_base = default_rule_base()
    q = np.zeros((rule_base.n_rules, rule_base.n_actions))
    runner = CompiledGames(config, rule_base)
    fql = FQLConfig()
    for j in range(games):
        invader = Pose(rng.uniform(6, 10), rng.uniform(6, 15), 0.0)
        guard = Pose(rng.uniform(0, 10), rng.uniform(20, 30), 0.0)
        runner.play(INVADER_FQL, GUARD_OPTIMAL, invader, guard, q, fql.factors(j), rng)
    return q


class _Timed:
    """Wraps an object; adds the wall time of the named methods to ``totals[label]``."""

    def __init__(self, inner, label: str, methods: tuple[str, ...], totals: dict[str, float]):
        self.config = getattr(inner, "config", None)
        self.name = getattr(inner, "name", label)
        for method in methods:
            setattr(self, method, timed(getattr(inner, method), label, totals))


def timed(fn, label: str, totals: dict[str, float]):
    """``fn`` wrapped to add its wall time [s] to ``totals[label]``."""

    def wrapper(*args, **kwargs):
        start = time.perf_counter()
        result = fn(*args, **kwargs)
        totals[label] = totals.get(label, 0.0) + time.perf_counter() - start
        return result

    return wrapper


def physics_game(
    q: np.ndarray,
    seed: int,
    config: GameConfig,
    params: PhysicsParams,
    totals: dict[str, float] | None = None,
    learning: bool = False,
):
    """Play one game; return (record, wall time [s]). ``totals`` turns on the breakdown.

    ``learning``: the invader learns (epoch-0 factors) on a copy of ``q``, so every repeat
    plays the same game.
    """
    streams = np.random.SeedSequence(seed).spawn(2)
    backend = _backend(config, params, seed, "game")
    invader = FQLInvader(
        q.copy(),
        default_rule_base(),
        FQLConfig().factors(0) if learning else FQLConfig().greedy(),
        config,
        np.random.default_rng(streams[1]),
    )
    guard = Guard(config, "optimal")
    players = (backend, invader, guard)
    if totals is not None:
        timed_backend = _Timed(backend, "backend step", ("step",), totals)
        timed_backend.reset = timed(backend.reset, "backend reset", totals)
        # The backend's own handle on stepSimulation, so physics and Python separate.
        backend._step_simulation = timed(backend.pb.stepSimulation, "stepSimulation", totals)
        players = (
            timed_backend,
            _Timed(invader, "FQL invader", ("reset", "command", "observe"), totals),
            _Timed(guard, "optimal guard", ("reset", "command", "observe"), totals),
        )
    try:
        start = time.perf_counter()
        record = play_game(*players, I0, G0)
        return record, time.perf_counter() - start
    finally:
        backend._step_simulation = backend.pb.stepSimulation


def bare_stepping(
    record, seed: int, config: GameConfig, params: PhysicsParams
) -> tuple[float, tuple]:
    """Replay ``record``'s commands in the same world; time only ``stepSimulation`` [s].

    Returns the time and the final true invader pose, to check the replay matches the game.
    """
    backend = _backend(config, params, seed, "replay")
    backend.reset(I0, G0)  # same generator state: same start jitter, same world
    pb, client = backend.pb, backend.client
    drive_i, drive_g = backend.drives
    v_i, v_g = backend.speeds
    substeps = range(params.substeps)
    total = 0.0
    for w_i, w_g in record.trajectory[:-1, 6:8]:
        drive_i.command(v_i, float(w_i))
        drive_g.command(v_g, float(w_g))
        start = time.perf_counter()
        for _ in substeps:
            pb.stepSimulation(physicsClientId=client)
        total += time.perf_counter() - start
    return total, backend.truth().invader


_BACKENDS: dict[tuple, PhysicsBackend] = {}


def _backend(config: GameConfig, params: PhysicsParams, seed: int, role: str) -> PhysicsBackend:
    """One backend per role and settings, kept across games as in a session or evaluation.

    Its generator is re-seeded before every game, so each game (and its replay) sees the
    same start jitter and tracker noise.
    """
    key = (role, config, params)
    backend = _BACKENDS.get(key)
    if backend is None:
        backend = _BACKENDS[key] = PhysicsBackend(config, params, rng=np.random.default_rng())
    fresh = np.random.default_rng(np.random.SeedSequence(seed).spawn(2)[0])
    backend.rng.bit_generator.state = fresh.bit_generator.state
    return backend


def run(
    games: int = 3,
    seed: int = 0,
    profile: bool = False,
    substeps: int | None = None,
    learning: bool = False,
    tracker_filter: str = "none",
) -> dict[str, float]:
    """Measure ``games`` repeats of the same game; return the figures.

    Times are the best of the repeats; the pipeline/bare ratio is the median over the
    (game, replay) pairs, which run back to back.
    """
    config = GameConfig()
    params = PhysicsParams(tracker=TrackerParams(filter=tracker_filter))
    if substeps is not None:
        params = replace(params, substeps=substeps)
    q = train_q_table(100, np.random.default_rng(seed), config)
    # Warm-up: the compiled FQL step, the URDF parse, the imports.
    physics_game(q, seed, config, params, learning=learning)
    walls, bares = [], []
    for _ in range(games):
        record, wall = physics_game(q, seed, config, params, learning=learning)
        bare, final = bare_stepping(record, seed, config, params)
        if (final.x, final.y) != tuple(record.trajectory[-1, :2]):
            raise RuntimeError("bare replay diverged from the game: not the same world")
        walls.append(wall)
        bares.append(bare)
    # The breakdown: instrumented games, the fastest of ``games`` kept (as for the totals).
    physics_game(q, seed, config, params, {}, learning)  # warm-up
    runs = []
    for _ in range(games):
        totals: dict[str, float] = {}
        run_record, run_wall = physics_game(q, seed, config, params, totals, learning)
        runs.append((run_wall, totals, run_record))
    timed_wall, totals, _ = min(runs, key=lambda r: r[0])
    if profile:
        profiler = cProfile.Profile()
        profiler.enable()
        physics_game(q, seed, config, params, learning=learning)
        profiler.disable()
        pstats.Stats(profiler).sort_stats("tottime").print_stats(15)
    for backend in _BACKENDS.values():
        backend.close()
    _BACKENDS.clear()
    wall, bare = min(walls), min(bares)
    # Each game is followed by its bare replay: the ratio of a pair sees the same machine load.
    ratio = float(np.median([w / b for w, b in zip(walls, bares, strict=True)]))
    game_time = record.steps * config.dt
    per_step = 1e6 / record.steps
    physics = totals.pop("stepSimulation")
    parts = {"physics (stepSimulation)": physics * per_step}
    parts["backend Python (drive, poses, tracker, contact)"] = (
        totals["backend step"] - physics
    ) * per_step
    parts["backend reset (world restore), per step"] = totals["backend reset"] * per_step
    parts["FQL invader"] = totals["FQL invader"] * per_step
    parts["optimal guard"] = totals["optimal guard"] * per_step
    parts["runner and rules (sim/core/game.py)"] = (
        timed_wall * per_step - sum(totals.values()) * per_step
    )
    return {
        "breakdown_us": parts,
        "timed_wall_us": timed_wall * per_step,
        "steps": record.steps,
        "outcome": record.outcome,
        "payoff": record.payoff,
        "game_time_s": game_time,
        "wall_s": wall,
        "bare_s": bare,
        "rtf": game_time / wall,
        "bare_rtf": game_time / bare,
        "ratio": ratio,
        "load": os.getloadavg()[0],
        "us_per_step": wall / record.steps * 1e6,
        "bare_us_per_step": bare / record.steps * 1e6,
        "substeps": params.substeps,
        "learning": learning,
    }


def engine_comparison(games: int = 3, seed: int = 0) -> dict[str, object]:
    """The same greedy FQL game on both engines, ``games`` alternating pairs; the figures."""
    from sim.physics.engines import robots_backend

    config = GameConfig()
    q = train_q_table(100, np.random.default_rng(seed), config)
    backends = {
        e: robots_backend(config, PhysicsParams.for_engine(e), rng=np.random.default_rng())
        for e in ("pybullet", "mujoco")
    }

    def play(engine: str):
        streams = np.random.SeedSequence(seed).spawn(2)
        backend = backends[engine]
        fresh = np.random.default_rng(streams[0])
        backend.rng.bit_generator.state = fresh.bit_generator.state
        backend.use_rng(backend.rng)
        invader = FQLInvader(
            q.copy(), default_rule_base(), FQLConfig().greedy(), config,
            np.random.default_rng(streams[1]),
        )  # fmt: skip
        start = time.perf_counter()
        record = play_game(backend, invader, Guard(config, "optimal"), I0, G0)
        return record, time.perf_counter() - start

    for engine in backends:  # warm-up: the compiled step, the URDF parse, the imports
        play(engine)
    rtf: dict[str, list[float]] = {e: [] for e in backends}
    records = {}
    for _ in range(games):
        for engine in backends:
            record, wall = play(engine)
            rtf[engine].append(record.steps * config.dt / wall)
            records[engine] = record
    for backend in backends.values():
        backend.close()
    ratios = [m / p for m, p in zip(rtf["mujoco"], rtf["pybullet"], strict=True)]
    return {
        "rtf": {e: max(v) for e, v in rtf.items()},
        "ratio": float(np.median(ratios)),
        "records": records,
        "load": os.getloadavg()[0],
    }


def build_parser() -> argparse.ArgumentParser:
    parser = script_parser(__doc__)
    parser.add_argument(
        "--games", type=positive_int, default=3, help="repeats of the game (the best is kept)"
    )
    parser.add_argument(
        "--seed", type=non_negative_int, default=0, help="seed of the game's noise and jitter"
    )
    parser.add_argument("--profile", action="store_true", help="also print a cProfile top 15")
    parser.add_argument(
        "--substeps",
        type=positive_int,
        help="physics substeps per 10 ms control step (default: the backend's)",
    )
    parser.add_argument(
        "--learning", action="store_true", help="the invader learns as it plays (online game)"
    )
    parser.add_argument(
        "--engine",
        choices=["pybullet", "mujoco"],
        default="pybullet",
        help="mujoco: the same game on both engines, MuJoCo's speed against PyBullet's",
    )
    parser.add_argument(
        "--tracker-filter",
        choices=["none", "kalman"],
        default="none",
        help="the state estimator between the tracker and the players",
    )
    return parser


def main(argv: list[str] | None = None) -> None:
    args = build_parser().parse_args(argv)
    if args.engine == "mujoco":
        c = engine_comparison(args.games, args.seed)
        print(
            "physics game, FQL invader (100-game Q-table, greedy) vs optimal guard, (5,5) vs "
            f"(5,25), each engine's calibrated drive, one core; best of {args.games} alternating "
            f"pairs; 1-min load average {c['load']:.2f}"
        )
        for engine, value in c["rtf"].items():
            r = c["records"][engine]
            print(
                f"  {engine:<9} real-time factor {value:6.1f}  ({r.steps} steps, {r.outcome}, "
                f"payoff {r.payoff:.3f})"
            )
        met = "met" if c["ratio"] >= 2.0 else "NOT met"
        print(f"  mujoco / pybullet: {c['ratio']:.2f} x (median of the pairs; >= 2: {met})")
        return
    f = run(args.games, args.seed, args.profile, args.substeps, args.learning, args.tracker_filter)
    mode = "learning (epoch-0 factors)" if f["learning"] else "greedy"
    print(
        f"physics game, FQL invader (100-game Q-table, {mode}) vs optimal guard, "
        f"(5,5) vs (5,25), {f['substeps']} substeps, tracker filter {args.tracker_filter}, one core"
    )
    print(
        f"  game: {f['outcome']} after {f['steps']} steps ({f['game_time_s']:.2f} s game time), "
        f"payoff {f['payoff']:.4f}"
    )
    print(
        f"  full pipeline : {f['wall_s']:8.3f} s wall  {f['us_per_step']:7.1f} us/step  "
        f"real-time factor {f['rtf']:6.1f}   (target >= 50)"
    )
    print(
        f"  bare stepping : {f['bare_s']:8.3f} s wall  {f['bare_us_per_step']:7.1f} us/step  "
        f"real-time factor {f['bare_rtf']:6.1f}"
    )
    print(
        f"  pipeline / bare stepping: {f['ratio']:.3f} x   (target <= 1.25; median over "
        f"game-replay pairs; 1-min load average {f['load']:.2f})"
    )
    print(
        f"  where a step's time goes (one instrumented game, {f['timed_wall_us']:.1f} us/step; "
        "the timers add a few us):"
    )
    for label, us in f["breakdown_us"].items():
        print(f"    {label:48s} {us:7.1f} us")


if __name__ == "__main__":
    main()
