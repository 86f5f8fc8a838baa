"""``territory train`` as an experiment: simulations on any executor, each stored as it ends.

:func:`train` runs the simulations of a :class:`learning.train.config.TrainingConfig` that are not
stored yet, stores each in ``run-NN/simulation.npz`` (atomically) the moment it finishes,
and writes the outputs of :mod:`learning.experiments.runs.train_outputs` once all are there (the
stored simulations are then removed: the outputs hold them). A killed run continues with
``resume=True``: the stored simulations are read back bit for bit, only the missing ones run,
and the outputs equal those of a run never interrupted, whatever the executor and the number
of workers (each simulation draws only from its own seed).

Executors (:mod:`learning.experiments.infra.executor`): ``process`` runs kinematic simulations on
threads of this process (the compiled loop releases the GIL) and physics ones on worker
processes; ``ray`` sends every simulation to Ray as a task.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

from learning.experiments.infra.executor import check_executor, executor_session, run_units
from learning.experiments.runs.train_outputs import (
    prepare_training_dir,
    start_training_dir,
    write_training,
)
from learning.train.config import SimulationResult, TrainingConfig, TrainingResult
from learning.train.run import (
    finish_training,
    run_simulation,
    run_simulations,
    simulate_physics,
    simulation_seeds,
)
from sim.core.config import GameConfig
from sim.core.record import GameRecord
from sim.team.game import TeamRecord
from sim.util import atomic
from sim.util.validate import ConfigError

SIMULATION = "simulation.npz"
"""File of a finished simulation, in its ``run-NN/`` directory."""

Progress = Callable[[int, int], None]
"""``progress(done_epochs, total_epochs)``."""


def train(
    config: TrainingConfig,
    out: str | Path,
    *,
    executor: str = "process",
    workers: int | None = None,
    address: str | None = None,
    resume: bool = False,
    force: bool = False,
    progress: Progress | None = None,
    game: GameConfig | None = None,
) -> tuple[TrainingResult, dict]:
    """Run (or, with ``resume``, continue) the training run ``config`` into ``out``.

    Returns the result and the summary written. A new run refuses a directory holding another
    one (or other files) unless ``force``; ``resume`` needs a directory holding this very run.
    A directory another process is training in is refused (all as :class:`ConfigError`,
    before anything runs).
    """
    out = Path(out)
    game = game or GameConfig()
    check_executor(executor, address)
    prepare_training_dir(out, config, force, resume)
    out.mkdir(parents=True, exist_ok=True)
    with atomic.exclusive_dir(out, "a training run"):
        prepare_training_dir(out, config, force, resume)  # again, now that the lock is held
        start_training_dir(out, config, resume)
        stored = load_simulations(out, config) if resume else {}
        todo = [i for i in range(config.runs) if i not in stored]
        start = time.perf_counter()
        ran = _simulate(config, out, todo, executor, workers, address, progress, game)
        result = finish_training(
            config, [*stored.values(), *ran.values()], time.perf_counter() - start, game
        )
        result.extra["resumed_runs"] = sorted(stored)
        result.extra["executor"] = executor
        summary = write_training(result, out, game)
        # The outputs hold every result now: the resume state goes, as a finished session's
        # checkpoint would be of no more use.
        for path in out.glob(f"run-*/{SIMULATION}"):
            path.unlink()
    return result, summary


def _simulate(
    config: TrainingConfig,
    out: Path,
    todo: list[int],
    executor: str,
    workers: int | None,
    address: str | None,
    progress: Progress | None,
    game: GameConfig,
) -> dict[int, SimulationResult]:
    if executor == "process" or not todo:
        return run_simulations(
            config, todo, workers, progress, game, on_result=lambda s: store_simulation(out, s)
        )
    units = [(config, i, game) for i in todo]
    task = simulate_physics if config.backend == "physics" else simulate_kinematic
    sims: dict[int, SimulationResult] = {}
    lost = "; finished simulations are stored: run again with --resume"
    with executor_session(executor, workers, address):
        for _, sim in run_units(task, units, executor, workers, lost=lost):
            store_simulation(out, sim)
            sims[sim.index] = sim
            if progress is not None:
                progress(len(sims) * config.epochs, len(todo) * config.epochs)
    return sims


def simulate_kinematic(unit: tuple[TrainingConfig, int, GameConfig]) -> SimulationResult:
    """Simulation ``unit = (config, index, game)`` on the kinematic model (a worker's task)."""
    config, index, game = unit
    return run_simulation(config, index, simulation_seeds(config)[index], game)


# -- storing simulations ----------------------------------------------------------------------

_RECORDS = ("first_test", "final_test")


def store_simulation(out: Path, sim: SimulationResult) -> None:
    """Write ``run-NN/simulation.npz``: everything :func:`load_simulations` needs, exactly."""
    arrays: dict[str, np.ndarray] = {
        "index": np.array(sim.index),
        "test_payoffs": sim.test_payoffs,
        "test_outcomes": sim.test_outcomes,
        "q": sim.q,
        "steps": np.array(sim.steps),
    }
    if sim.critic is not None:
        arrays["critic"] = sim.critic
    for name in _RECORDS:
        rec = getattr(sim, name)
        if isinstance(rec, TeamRecord):
            arrays[f"{name}_trajectory"] = rec.trajectory
            arrays[f"{name}_team"] = np.array([rec.steps, rec.dt, rec.n_guards])
            arrays[f"{name}_outcomes"] = np.array(rec.outcomes)
            arrays[f"{name}_payoffs"] = np.array(rec.payoffs)
            arrays[f"{name}_invader_steps"] = np.array(rec.invader_steps)
            continue
        arrays[f"{name}_trajectory"] = rec.trajectory
        arrays[f"{name}_header"] = np.array([rec.payoff, rec.steps, rec.dt])
        arrays[f"{name}_outcome"] = np.array(rec.outcome)
    path = out / f"run-{sim.index:02d}" / SIMULATION
    path.parent.mkdir(parents=True, exist_ok=True)
    with atomic.atomic_path(path) as tmp, open(tmp, "wb") as fh:
        np.savez(fh, **arrays)


def load_simulations(out: Path, config: TrainingConfig) -> dict[int, SimulationResult]:
    """The simulations stored in ``out`` (``{index: result}``); a damaged file is refused."""
    sims = {}
    for i in range(config.runs):
        path = out / f"run-{i:02d}" / SIMULATION
        if not path.is_file():
            continue
        a = atomic.read_npz(path, "stored simulation", ("q", "test_payoffs"), ConfigError)
        records = {}
        for name in _RECORDS:
            if f"{name}_team" in a:
                steps, dt, n_guards = (float(v) for v in a[f"{name}_team"])
                records[name] = TeamRecord(
                    outcomes=tuple(str(o) for o in a[f"{name}_outcomes"]),
                    payoffs=tuple(float(v) for v in a[f"{name}_payoffs"]),
                    invader_steps=tuple(int(v) for v in a[f"{name}_invader_steps"]),
                    steps=int(steps),
                    dt=dt,
                    n_guards=int(n_guards),
                    trajectory=a[f"{name}_trajectory"],
                )
                continue
            payoff, steps, dt = (float(v) for v in a[f"{name}_header"])
            records[name] = GameRecord(
                a[f"{name}_trajectory"], str(a[f"{name}_outcome"]), payoff, int(steps), dt
            )
        if int(a["index"]) != i or a["test_payoffs"].shape != (config.epochs,):
            raise ConfigError(f"--out: {path} does not belong to this training run")
        if ("critic" in a) != (config.learner == "facl"):
            raise ConfigError(f"--out: {path} was made by another learner than {config.learner}")
        sims[i] = SimulationResult(
            i,
            a["test_payoffs"],
            a["test_outcomes"],
            a["q"],
            **records,
            steps=int(a["steps"]),
            critic=a.get("critic"),
        )
    return sims
