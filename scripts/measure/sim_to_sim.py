"""Sim-to-sim: the same robots, tables and games on PyBullet and on MuJoCo.

Each engine runs with its own calibrated drive (``PhysicsParams.for_engine``); a table's games
on the two engines draw from the same seed (the same start jitter and tracker noise draws), so
a per-table difference is the engine alone. Parts:

1. the NE invader against the optimal and the irrational guard, ``--games`` games each;
2. every table of the paper's FQL training against the optimal guard (10 runs x 400 epochs
   on seed 100: the reproduction's tables) and of the actor-critic's (``improved``), each
   played ``--games`` games on each engine; the per-table gap MuJoCo - PyBullet with its 95 %
   interval, and each engine's gap to the model with the same start jitter;
3. online sessions on both engines (``--sessions`` replicates, seed 100: 100 games vs the
   optimal guard, 50 vs the irrational guard): the paper's FQL from a zero table and the
   actor-critic, the same session seeds on both (on PyBullet: the reproduction's robots rows);
4. traction: the paper FQL's median table frozen on floors of falling friction, both engines;
5. every online set of a finished reproduction (``--reproduction DIR``) that ran on the PyBullet
   robots, played again on the MuJoCo robots: the same configurations, seeds and tables but
   the engine (and its calibrated drive), beside the reproduction's own PyBullet figures.

    python scripts/measure/sim_to_sim.py [--games 10] [--sessions 5] [--parts 1,2,3,4] [--out DIR]
    python scripts/measure/sim_to_sim.py --parts 5 --reproduction runs/reproduce
"""

from __future__ import annotations

import argparse
import os
import time
from pathlib import Path
from typing import Any

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numpy as np

from learning.cli.common import positive_int, script_parser
from learning.experiments.judge.evaluate import evaluate_table
from learning.presets import EVALUATION_SEED, preset
from learning.train.run import run_training
from sim.physics import PhysicsParams
from sim.util.stats import format_interval, mean_interval

ENGINES = ("pybullet", "mujoco")
FRICTIONS = (1.0, 0.6, 0.3, 0.2)
"""Floor friction coefficients of the traction part [-]."""


def _level(table, guard: str, engine: str, games: int, seed, workers: int, **changes) -> float:
    params = PhysicsParams.for_engine(engine, **changes)
    e = evaluate_table(table, guard, "physics", games, seed, params, workers=workers)
    return e.summary()["mean"]


def ne_part(games: int, workers: int) -> None:
    print(f"1. the NE invader, {games} games per engine (the same draws on both)")
    for guard in ("optimal", "irrational"):
        cells = []
        for engine in ENGINES:
            params = PhysicsParams.for_engine(engine)
            e = evaluate_table("ne", guard, "physics", games, EVALUATION_SEED, params,
                               workers=workers).summary()  # fmt: skip
            cells.append(f"{engine} {e['mean']:.3f} +- {e['std']:.3f} sd ({e['reached']} reached)")
        print(f"  vs the {guard:<10} guard: " + "; ".join(cells))


def _tables(name: str, workers: int):
    config = preset(name, guard="optimal", runs=10, epochs=400, seed=EVALUATION_SEED)
    result = run_training(config, workers=workers)
    return [config.table(s) for s in result.simulations], result


def tables_part(games: int, workers: int) -> dict[str, Any]:
    from sim.registry import jittered_model

    print(f"\n2. every trained table vs the optimal guard, {games} games a table and engine")
    medians = {}
    for name in ("paper", "improved"):
        tables, result = _tables(name, workers)
        medians[name] = result.median_table()
        level: dict[str, list[float]] = {e: [] for e in (*ENGINES, "model")}
        for k, table in enumerate(tables):
            seed = np.random.SeedSequence(EVALUATION_SEED, spawn_key=(7, k))
            for engine in ENGINES:
                level[engine].append(_level(table, "optimal", engine, games, seed, workers))
            model = evaluate_table(table, "optimal", "kinematic", games, seed,
                                   world=jittered_model)  # fmt: skip
            level["model"].append(model.summary()["mean"])
        lv = {e: np.array(v) for e, v in level.items()}
        print(f"  {name:<9}: model (start jitter) {format_interval(mean_interval(lv['model']), 3)}")
        for engine in ENGINES:
            gap = mean_interval(lv[engine] - lv["model"])
            print(
                f"  {'':<9}  {engine:<9} {format_interval(mean_interval(lv[engine]), 3)}; "
                f"gap to the model {format_interval(gap, 3)}"
            )
        between = lv["mujoco"] - lv["pybullet"]
        close = int(np.sum(np.abs(between) <= 0.3))
        print(
            f"  {'':<9}  per table mujoco - pybullet {format_interval(mean_interval(between), 3)}"
            f"; {close} / {len(between)} tables within 0.3"
        )
    return medians


def online_part(sessions: int, out: Path, workers: int) -> None:
    from learning.experiments.online.config import ONLINE_PRESETS, SessionConfig
    from learning.experiments.online.replicates import run_replicates

    print(f"\n3. online, {sessions} sessions each (seed 100; last 20 games)")
    for guard, games in (("optimal", 100), ("irrational", 50)):
        for label, learner in (("paper FQL, zero table", "paper"), ("actor-critic", "improved")):
            cells = []
            for engine in ENGINES:
                extra = ONLINE_PRESETS["improved"] if learner == "improved" else {}
                config = SessionConfig(
                    guard=guard, backend="physics", games=games, seed=EVALUATION_SEED,
                    physics=PhysicsParams.for_engine(engine), **extra,
                )  # fmt: skip
                tag = "ac" if extra else "fql"
                where = (
                    out / f"online-{engine}-{tag}"
                    if guard == "optimal"
                    else (out / f"online-{engine}-{tag}-{guard}")
                )
                resume = (where / "replicates.json").is_file()
                result = run_replicates(config, sessions, where, resume=resume, workers=workers)
                s = result.summary
                reached = sum(s.get("reached_per_session", []) or [])
                cells.append(
                    f"{engine} {format_interval(s['level'], 3)}"
                    + (f", {reached} reached" if guard == "irrational" else "")
                )
            print(f"  vs {guard:<10} {games:>3} games, {label:<22}: " + "; ".join(cells))


def traction_part(median, games: int, workers: int) -> None:
    print(f"\n4. traction: the paper FQL's median table frozen, {games} games per floor")
    for mu in FRICTIONS:
        levels = [
            _level(median, "optimal", e, games, EVALUATION_SEED, workers, floor_friction=mu)
            for e in ENGINES
        ]
        cells = [f"{e} {v:.3f}" for e, v in zip(ENGINES, levels, strict=True)]
        print(f"  floor friction {mu:.1f}: " + "; ".join(cells))


def reproduction_sets_part(reproduction: Path, out: Path, workers: int) -> None:
    import json
    from dataclasses import replace

    from learning.experiments.online.replicates import run_replicates
    from learning.experiments.paper.reproduce import FULL, session_sets
    from sim.physics.params import CALIBRATED_SEPARATION

    report = json.loads((reproduction / "report.json").read_text())
    tables = {g: s["qtables"][s["median_run"]] for g, s in report["studies"].items()}
    sets = session_sets(out, FULL, report["seed"], tables)
    print(f"\n5. the reproduction's online sets on the robots ({reproduction}), on both engines")
    for name, batch in sets.items():
        c = batch.config
        if c.backend != "physics":
            continue
        physics = replace(
            c.physics, engine="mujoco", wheel_separation=CALIBRATED_SEPARATION["mujoco"]
        )
        where = out / f"online-{name}"
        resume = (where / "replicates.json").is_file()
        mj = run_replicates(
            replace(c, physics=physics), batch.replicates, where, resume=resume, workers=workers
        ).summary
        pb = report["online"][name]
        cells = []
        for engine, s in (("pybullet", pb), ("mujoco", mj)):
            streaks = s["sessions_ending_on_a_streak_over_10"]
            cells.append(
                f"{engine} {format_interval(s['level'], 3)}, {s['reached']} / {s['reached_of']}"
                f" reached, {streaks} end > 10 in a row"
            )
        print(f"  {name:<32}: " + "; ".join(cells))


def build_parser() -> argparse.ArgumentParser:
    p = script_parser(__doc__)
    p.add_argument("--games", type=positive_int, default=10, help="games per table and engine")
    p.add_argument("--sessions", type=positive_int, default=5, help="online replicates")
    p.add_argument("--parts", default="1,2,3,4", help="which parts to run, e.g. 1,2")
    p.add_argument("--out", type=Path, default=Path("runs/sim-to-sim"), help="session output")
    p.add_argument(
        "--reproduction", type=Path, default=Path("runs/reproduce"), help="part 5: its directory"
    )
    p.add_argument("--workers", type=positive_int, default=os.cpu_count() or 1, help="processes")
    return p


def main(argv: list[str] | None = None) -> None:
    args = build_parser().parse_args(argv)
    parts = {int(p) for p in args.parts.split(",")}
    start = time.perf_counter()
    print(
        "each engine with its calibrated drive: s = "
        + ", ".join(f"{e} {PhysicsParams.for_engine(e).wheel_separation}" for e in ENGINES)
    )
    if 1 in parts:
        ne_part(args.games, args.workers)
    medians = tables_part(args.games, args.workers) if parts & {2, 4} else {}
    if 3 in parts:
        online_part(args.sessions, args.out, args.workers)
    if 4 in parts:
        traction_part(medians["paper"], args.games, args.workers)
    if 5 in parts:
        reproduction_sets_part(args.reproduction, args.out, args.workers)
    print(f"\nwall {time.perf_counter() - start:.0f} s")


if __name__ == "__main__":
    main()
