"""Training (paper Algorithm 2, train-test): N independent simulations of E epochs each.

Simulations get independent random streams spawned from one ``numpy.random.SeedSequence`` and
run on threads (the compiled loop releases the GIL) or, on the physics robots, in processes,
so the results do not depend on the number of workers. This module chooses the trainer: the
two-player one (:mod:`.invader`) or the team one (:mod:`.team`).
"""

from __future__ import annotations

import multiprocessing
import os
import threading
import time
from collections.abc import Callable, Sequence
from concurrent.futures import ThreadPoolExecutor, wait

import numpy as np

from learning.train.config import (
    SimulationResult,
    TrainingConfig,
    TrainingResult,
)
from learning.train.invader import (
    ne_benchmark,
    physics_benchmarks,
    reach_test,
    run_invader_simulation,
)
from learning.train.pool import run_tasks
from learning.train.team import evaluate_team_tables, run_team_simulation, team_benchmark
from sim.core.config import GameConfig
from sim.util.validate import ConfigError


def run_simulation(
    config: TrainingConfig,
    index: int,
    seed: np.random.SeedSequence,
    game: GameConfig | None = None,
    engine: str = "compiled",
    on_epoch: Callable[[int], None] | None = None,
    epochs: int | None = None,
) -> SimulationResult:
    """Run simulation ``index`` of the training run (Algorithm 2) from its own seed sequence.

    A two-player run plays :func:`learning.train.invader.run_invader_simulation`
    (``engine="plain"``: the per-step Python runner, the same numbers far slower;
    ``engine="physics"``: the physics robots, ``config.physics``), a team run (``config.teams``
    not ``1v1``) :func:`learning.train.team.run_team_simulation`. ``epochs`` overrides
    ``config.epochs`` (to time a prefix).
    """
    game = game or GameConfig()
    if config.teams != "1v1":
        return run_team_simulation(config, index, seed, game, on_epoch, epochs)
    return run_invader_simulation(config, index, seed, game, engine, on_epoch, epochs)


def simulation_seeds(config: TrainingConfig) -> list[np.random.SeedSequence]:
    """The seed sequence of each simulation: children of ``SeedSequence(config.seed)``."""
    return np.random.SeedSequence(config.seed).spawn(config.runs)


def run_training(
    config: TrainingConfig,
    workers: int | None = None,
    progress: Callable[[int, int], None] | None = None,
    game: GameConfig | None = None,
) -> TrainingResult:
    """Run all simulations of a training run here, on ``workers`` threads or processes.

    ``progress(done_epochs, total_epochs)`` is called from the calling thread about ten
    times a second while the training runs. See :func:`run_simulations`.
    """
    start = time.perf_counter()
    sims = run_simulations(config, range(config.runs), workers, progress, game)
    return finish_training(config, list(sims.values()), time.perf_counter() - start, game)


def run_simulations(
    config: TrainingConfig,
    indices: Sequence[int],
    workers: int | None = None,
    progress: Callable[[int, int], None] | None = None,
    game: GameConfig | None = None,
    on_result: Callable[[SimulationResult], None] | None = None,
) -> dict[int, SimulationResult]:
    """Run the simulations numbered ``indices`` on this machine; ``{index: result}``.

    Kinematic simulations run on threads (the compiled loop releases the GIL); physics ones
    in processes (PyBullet holds it), through :func:`learning.train.pool.run_tasks`. A
    simulation's result depends only on its index and the config, so any subset, in any
    order, on any number of workers gives the same results. ``on_result`` is called here as
    each finishes (to store it at once); ``progress`` counts epochs over ``indices``.
    """
    game = game or GameConfig()
    workers = workers or os.cpu_count() or 1
    seeds = simulation_seeds(config)
    indices = list(indices)
    total = len(indices) * config.epochs
    if not indices:
        return {}
    if config.backend == "physics":
        sims = _physics_simulations(config, indices, game, workers, progress, on_result)
    else:
        sims = _threaded_simulations(config, indices, seeds, game, workers, progress, on_result)
    if progress is not None:
        progress(total, total)
    return dict(sorted(sims.items()))


def finish_training(
    config: TrainingConfig,
    sims: Sequence[SimulationResult],
    wall_s: float,
    game: GameConfig | None = None,
) -> TrainingResult:
    """The training run of ``sims`` (every run, any order) with its benchmarks played."""
    game = game or GameConfig()
    sims = sorted(sims, key=lambda s: s.index)
    if [s.index for s in sims] != list(range(config.runs)):
        raise ConfigError(f"runs: {config.runs} simulations are needed, got {len(sims)}")
    tables = [config.table(s) for s in sims]
    if config.teams != "1v1":
        ne_team = team_benchmark(config.teams, config.guard, game)
        evaluation = evaluate_team_tables(tables, config.teams, game)
        result = TrainingResult(config, list(sims), ne_team.team_payoff, [], wall_s)
        result.extra.update(ne_reached=ne_team.reached, evaluation=evaluation)
        return result
    if config.backend == "physics":
        ne, reach = physics_benchmarks(config, tables, game)
    else:
        ne = ne_benchmark(config.guard, config.test_invader, config.test_guard, game)
        reach = [reach_test(t, game) for t in tables]
    return TrainingResult(
        config=config, simulations=list(sims), ne_payoff=ne, reach_payoffs=reach, wall_s=wall_s
    )


def _threaded_simulations(config, indices, seeds, game, workers, progress, on_result):
    done = dict.fromkeys(indices, 0)
    lock = threading.Lock()
    total = len(indices) * config.epochs

    def on_epoch(index: int) -> None:
        with lock:
            done[index] += 1

    sims = {}
    with ThreadPoolExecutor(max_workers=workers) as pool:
        pending = {
            pool.submit(run_simulation, config, i, seeds[i], game, "compiled", on_epoch)
            for i in indices
        }
        while pending:
            if progress is not None:
                progress(sum(done.values()), total)
            finished, pending = wait(pending, timeout=0.1)
            for future in finished:
                sim = future.result()
                sims[sim.index] = sim
                if on_result is not None:
                    on_result(sim)
    return sims


_EPOCHS_DONE = None  # a worker process's view of the shared progress counters


def _init_worker(counters) -> None:
    global _EPOCHS_DONE
    _EPOCHS_DONE = counters


def _count_epoch(index: int) -> None:
    if _EPOCHS_DONE is not None:
        _EPOCHS_DONE[index] += 1


def simulate_physics(unit: tuple[TrainingConfig, int, GameConfig]) -> SimulationResult:
    """Simulation ``unit = (config, index, game)`` on the physics robots (a worker's task)."""
    config, index, game = unit
    seed = simulation_seeds(config)[index]
    return run_simulation(config, index, seed, game, "physics", _count_epoch)


def _physics_simulations(config, indices, game, workers, progress, on_result):
    # PyBullet holds the GIL while it steps, so the simulations run in processes; their
    # epochs are counted in shared memory, reported here by a thread while the parent waits.
    counters = multiprocessing.get_context("spawn").Array("i", config.runs, lock=False)
    total = len(indices) * config.epochs
    stop = threading.Event()

    def report() -> None:
        while progress is not None and not stop.wait(0.2):
            progress(sum(counters[i] for i in indices), total)

    sims = {}
    units = [(config, i, game) for i in indices]
    threading.Thread(target=report, daemon=True).start()
    try:
        for _, sim in run_tasks(
            simulate_physics, units, workers, initializer=_init_worker, initargs=(counters,)
        ):
            sims[sim.index] = sim
            if on_result is not None:
                on_result(sim)
    finally:
        stop.set()
    return sims
