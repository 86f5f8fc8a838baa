"""``territory tune``: the hyper-parameter searches behind the presets, on Optuna, resumable.

A *study* (Optuna's) is stored in a relational database (default: SQLite in ``OUT/tune.db``;
any SQLAlchemy URL, so that many machines can share one) under the name of its space
(:mod:`learning.experiments.tune.spaces`). Each *trial* samples the space's parameters with a
seeded TPE sampler and returns :func:`evaluate` on the space's tuning seeds, a payoff to
minimise (lower is better for the invader). :func:`tune` runs trials on worker processes
(each calls ``study.optimize`` against the same storage and dies with its parent) until the
study holds the requested number of COMPLETE trials, then re-runs the best trial and the
shipped setting on held-out evaluation seeds and writes ``tune.json``, ``trials.csv`` and
``history.png``.

Objective (:func:`evaluate`):

- ``training`` spaces: for each seed, ``runs`` simulations of ``epochs`` epochs
  (:func:`learning.train.run.run_simulation`, the compiled loop, against the optimal guard),
  then every final table played greedily from ``starts`` start pairs drawn from the paper's
  training region with ``np.random.default_rng([seed, 7])`` (the same pairs for every trial;
  from the whole arena, the seed's arena search starts: :func:`start_pairs`); the value is the
  mean payoff over seeds x runs x starts.
- ``online`` spaces: for each seed, a fresh actor-critic plays :data:`ONLINE_GAMES` learning
  games from invader (5, 5) vs guard (5, 25), game ``k`` with the schedule's factors at ``k``,
  on the compiled model; the value is the mean of the last :data:`ONLINE_TAIL` payoffs,
  averaged over the seeds.

Every draw comes from a generator seeded by the seed alone, so a trial's value depends only
on its parameters (and the budget); the order the sampler proposes parameters in does not
(parallel TPE sees the trials in the order they finish, which is not reproducible).

Resuming: trials a dead process left RUNNING (``kill -9``) are marked FAIL and not counted.
A trial records its process (host, pid and the pid's start time) when it starts; a RUNNING
trial of this host whose process is gone, or one with no process recorded that started
before this command, is failed here. Trials of other hosts are failed by Optuna's heartbeat
once they have been silent for :data:`GRACE_S`.
"""

from __future__ import annotations

import csv
import io
import os
import socket
import sys
import time
import warnings
from collections.abc import Callable, Sequence
from concurrent.futures import ThreadPoolExecutor
from dataclasses import asdict, dataclass, replace
from datetime import datetime
from functools import partial
from pathlib import Path
from typing import TYPE_CHECKING, Any, TextIO

import numpy as np

from learning.experiments.tune.spaces import (
    MAX_TRIALS,
    MAX_TUNE_SEED,
    SHIPPED_PRESET,
    SPACES,
    STORAGE_FILE,
    Space,
)
from learning.facl import FACLConfig
from learning.fuzzy import default_rule_base
from learning.kernels.pair import CompiledACGames
from learning.presets import EVALUATION_SEEDS
from learning.train.config import TrainingConfig
from learning.train.guard import (
    GuardTrainingConfig,
    fixed_payoff,
    guard_payoffs,
    run_guard_simulation,
)
from learning.train.guard import simulation_seeds as guard_simulation_seeds
from learning.train.invader import greedy_payoffs
from learning.train.pool import run_tasks
from learning.train.run import run_simulation, simulation_seeds
from sim.core.config import DEFAULT_GUARD_START, DEFAULT_INVADER_START, GameConfig
from sim.core.policies import GUARD_OPTIMAL, Pose
from sim.core.starts import ARENA_REGION, TrainingRegion
from sim.util import atomic
from sim.util.limits import MAX_EPOCHS, MAX_RUNS
from sim.util.stats import format_interval, mean_interval
from sim.util.validate import ConfigError, check_choice, check_int, check_number

if TYPE_CHECKING:
    import optuna

ONLINE_GAMES = 100
"""Learning games of one online session of the ``facl-online`` objective [-] (paper 7.2)."""
ONLINE_TAIL = 20
"""Last games of a session whose mean payoff is its value [-]."""
EVALUATION_COUNT = 3
"""How many of :data:`learning.presets.EVALUATION_SEEDS` the best trial is re-run on [-]."""
MAX_STARTS = 10_000
"""Most start pairs each final table is played from [-]."""
HEARTBEAT_S = 60
"""Seconds between the heartbeats of a running trial in the storage [s]."""
GRACE_S = 600
"""A RUNNING trial silent for this long is failed by whichever process looks next [s]."""
STARTS_STREAM = 7
"""Second word of the seed of a tuning seed's start pairs: ``default_rng([seed, 7])``."""
TIES_STREAM = 8
"""Second word of the seed breaking a table's ties: ``default_rng([seed, 8, run])``."""
ONLINE_STREAM = 9
"""Second word of the seed of an online session's exploration: ``default_rng([seed, 9])``."""
DEFAULT_TRIALS = 40
"""COMPLETE trials a sampler's study holds unless told [-]."""
FILES = {"summary": "tune.json", "trials": "trials.csv", "history": "history.png"}
"""What :func:`tune` writes in ``out``."""


@dataclass(frozen=True)
class Budget:
    """How much a trial of a training space plays (an online trial's budget is fixed)."""

    runs: int = 10
    """Simulations per tuning seed [-]."""
    epochs: int = 400
    """Epochs per simulation [-]."""
    starts: int = 8
    """Start pairs each final table is played from [-]."""
    grid: bool = False
    """The trials are the space's grid points (``--grid``), each with its own epochs where it
    has them."""

    def __post_init__(self) -> None:
        check_int("--runs", self.runs, 1, MAX_RUNS)
        check_int("--epochs", self.epochs, 1, MAX_EPOCHS)
        check_int("--starts", self.starts, 1, MAX_STARTS)


@dataclass(frozen=True)
class Evaluation:
    """The objective of one setting on some seeds, with every table's (or session's) value."""

    seeds: tuple[int, ...]
    values: np.ndarray
    """``(seeds, runs)`` mean payoff of each table over its starts, or ``(seeds,)`` each
    session's mean payoff over its last games [units]."""

    @property
    def value(self) -> float:
        """The objective: the mean of :attr:`values` [units]."""
        return float(np.mean(self.values))

    def summary(self) -> dict[str, Any]:
        """The mean with its 95 % t interval over the tables (or sessions), JSON-ready."""
        return {
            "seeds": list(self.seeds),
            **mean_interval(self.values.ravel()),
            "values": self.values.tolist(),
        }


def start_pairs(
    seed: int, count: int, region: TrainingRegion | None = None
) -> list[tuple[Pose, Pose]]:
    """The ``count`` (invader, guard) start pairs a tuning seed's tables are played from.

    Drawn from the paper's training region with ``np.random.default_rng([seed, 7])``. From the
    whole arena (``region`` the arena's), a seed's starts are those every search from the arena
    plays (:func:`learning.experiments.judge.regret.arena_starts`: one stream of arena search
    starts, never the league's set).
    """
    if region == ARENA_REGION:
        from learning.experiments.judge.regret import arena_starts

        return arena_starts(seed, count)
    rng = np.random.default_rng([seed, STARTS_STREAM])
    region = region or TrainingRegion()
    return [region.draw(rng) for _ in range(count)]


def table_value(
    config: TrainingConfig,
    run: int,
    seed: np.random.SeedSequence,
    starts: Sequence[tuple[Pose, Pose]],
    game: GameConfig | None = None,
) -> float:
    """Train simulation ``run`` of ``config``, then its table's mean greedy payoff [units]."""
    sim = run_simulation(config, run, seed, game)
    tables = (sim.q,) if sim.critic is None else (sim.q, sim.critic)
    rng = np.random.default_rng([config.seed, TIES_STREAM, run])
    return float(np.mean(greedy_payoffs(config, tables, starts, rng, game)))


def analytic_guard_payoffs(
    invader: str,
    starts: Sequence[tuple[Pose, Pose]],
    game: GameConfig | None = None,
    guard: str = "optimal",
) -> np.ndarray:
    """The analytic ``guard``'s payoff [units] against the fixed ``invader`` from each start."""
    return np.array([fixed_payoff(invader, guard, (i.x, i.y), (g.x, g.y), game) for i, g in starts])


def guard_value(
    config: GuardTrainingConfig,
    run: int,
    seed: np.random.SeedSequence,
    starts: Sequence[tuple[Pose, Pose]],
    game: GameConfig | None = None,
    reference: dict[str, np.ndarray] | None = None,
) -> float:
    """Train guard simulation ``run`` of ``config``; its table's mean shortfall [units].

    The shortfall of a start is an analytic guard's payoff against an invader there minus the
    learned guard's (played greedily): 0 plays as that guard, negative better. ``reference``
    maps each judging invader to the analytic guard's payoffs from ``starts`` (default:
    ``config.invader`` and the optimal guard); the value is the mean over invaders and starts.
    """
    sim = run_guard_simulation(config, run, seed, game)
    if reference is None:
        reference = {config.invader: analytic_guard_payoffs(config.invader, starts, game)}
    shortfalls = []
    for invader, payoffs in reference.items():
        rng = np.random.default_rng([config.seed, TIES_STREAM, run])
        learned = guard_payoffs(config, sim.guard, invader, starts, rng, game)
        shortfalls.append(payoffs - learned)
    return float(np.mean(shortfalls))


def session_value(facl: FACLConfig, seed: int, game: GameConfig | None = None) -> float:
    """One online session of a fresh actor-critic on the model: its last games' mean [units].

    :data:`ONLINE_GAMES` learning games from invader (5, 5) vs the optimal guard at (5, 25),
    game ``k`` with ``facl.factors(k)``, the tables kept from game to game.
    """
    game = game or GameConfig()
    rb = default_rule_base()
    games = CompiledACGames(facl.heading_sets, game, rb)
    actor, critic = facl.new_tables(rb)
    rng = np.random.default_rng([seed, ONLINE_STREAM])
    invader, guard = Pose(*DEFAULT_INVADER_START, 0.0), Pose(*DEFAULT_GUARD_START, 0.0)
    payoffs = [
        games.play(GUARD_OPTIMAL, invader, guard, actor, critic, facl.factors(k), rng)[2]
        for k in range(ONLINE_GAMES)
    ]
    return float(np.mean(payoffs[-ONLINE_TAIL:]))


def evaluate(
    space: Space,
    params: dict[str, float],
    seeds: Sequence[int],
    budget: Budget | None = None,
    threads: int = 1,
    game: GameConfig | None = None,
) -> Evaluation:
    """The objective of ``params`` on ``seeds`` (see the module docstring), on ``threads``.

    The compiled loop releases the GIL, so the tables (or sessions) run on threads; the value
    does not depend on their number.
    """
    budget = budget or Budget()
    epochs = space.grid_epochs(params) if budget.grid else None
    if epochs is not None:
        budget = replace(budget, epochs=epochs)
    setting = space.build(params)
    tasks: list[Callable[[], float]] = []
    if space.kind == "online":
        for s in seeds:
            tasks.append(partial(session_value, setting, s, game))
        shape: tuple[int, ...] = (len(seeds),)
    elif space.kind == "guard":
        for s in seeds:
            config = replace(setting, seed=s, runs=budget.runs, epochs=budget.epochs)
            sim_seeds = guard_simulation_seeds(config)
            pairs = start_pairs(s, budget.starts, config.region)
            # The reference guard's payoffs depend on the starts alone: once per seed.
            reference = {
                inv: analytic_guard_payoffs(inv, pairs, game, space.reference)
                for inv in space.invaders or (config.invader,)
            }
            for r in range(budget.runs):
                tasks.append(partial(guard_value, config, r, sim_seeds[r], pairs, game, reference))
        shape = (len(seeds), budget.runs)
    else:
        for s in seeds:
            config = replace(
                setting, guard="optimal", seed=s, runs=budget.runs, epochs=budget.epochs
            )
            sim_seeds = simulation_seeds(config)
            pairs = start_pairs(s, budget.starts, config.region)
            for r in range(budget.runs):
                tasks.append(partial(table_value, config, r, sim_seeds[r], pairs, game))
        shape = (len(seeds), budget.runs)
    if threads <= 1 or len(tasks) == 1:
        values = [task() for task in tasks]
    else:
        with ThreadPoolExecutor(max_workers=threads) as pool:
            values = list(pool.map(lambda task: task(), tasks))
    return Evaluation(tuple(int(s) for s in seeds), np.array(values).reshape(shape))


# -- storage -----------------------------------------------------------------------------------


def default_storage(out: Path) -> str:
    """``sqlite:///OUT/tune.db`` with ``out`` made absolute (worker processes open it too)."""
    return f"sqlite:///{(Path(out).resolve() / STORAGE_FILE).as_posix()}"


def check_storage(url: str) -> str:
    """``url`` if it is a database URL SQLAlchemy knows (raises :class:`ConfigError`)."""
    from sqlalchemy.engine import make_url
    from sqlalchemy.exc import ArgumentError, NoSuchModuleError

    example = "DIALECT[+DRIVER]://..., e.g. sqlite:///tune.db or postgresql://HOST/DB"
    try:
        parsed = make_url(url)
    except (ArgumentError, ValueError):
        raise ConfigError(f"--storage: {url!r} is not a database URL ({example})") from None
    try:
        parsed.get_dialect()
    except NoSuchModuleError:
        raise ConfigError(
            f"--storage: unknown database {parsed.drivername!r} in {url!r} ({example})"
        ) from None
    if parsed.get_backend_name() == "sqlite" and parsed.database in (None, "", ":memory:"):
        raise ConfigError(
            "--storage: an in-memory SQLite database is not shared with the worker "
            "processes; give a file, e.g. sqlite:///tune.db"
        )
    return url


def shown_storage(url: str) -> str:
    """``url`` with any password masked (for the outputs)."""
    from sqlalchemy.engine import make_url

    return make_url(url).render_as_string(hide_password=True)


def _sqlite_file(url: str) -> Path | None:
    from sqlalchemy.engine import make_url

    parsed = make_url(url)
    return Path(parsed.database) if parsed.get_backend_name() == "sqlite" else None


def open_storage(url: str) -> optuna.storages.RDBStorage:
    """The Optuna RDB storage at ``url``, with heartbeats (raises :class:`ConfigError`)."""
    import optuna
    from sqlalchemy.exc import SQLAlchemyError

    engine_kwargs: dict[str, Any] = {}
    if _sqlite_file(url) is not None:
        # Several processes write to one SQLite file: wait for its lock rather than fail.
        engine_kwargs["connect_args"] = {"timeout": 60}
    try:
        with warnings.catch_warnings():  # heartbeats are an "experimental" argument
            warnings.simplefilter("ignore", optuna.exceptions.ExperimentalWarning)
            return optuna.storages.RDBStorage(
                url,
                engine_kwargs=engine_kwargs,
                heartbeat_interval=HEARTBEAT_S,
                grace_period=GRACE_S,
            )
    except (SQLAlchemyError, ImportError, RuntimeError) as err:
        first = str(err).strip().splitlines()[0] if str(err).strip() else type(err).__name__
        raise ConfigError(f"--storage: cannot open {shown_storage(url)}: {first}") from None


def study_exists(url: str, name: str) -> bool:
    """The storage at ``url`` holds a study called ``name`` (a missing SQLite file: no)."""
    import optuna

    path = _sqlite_file(url)
    if path is not None and not path.exists():
        return False  # do not create the file just to look
    return name in optuna.study.get_all_study_names(open_storage(url))


# -- the trials' processes ---------------------------------------------------------------------


def _process_token(pid: int) -> str | None:
    """An identity of the running process ``pid``, or None when it is gone.

    On Linux its start time (``/proc/PID/stat`` field 22), so a reused pid is another
    process; elsewhere the pid alone.
    """
    if sys.platform.startswith("linux"):
        try:
            stat = Path(f"/proc/{pid}/stat").read_text()
        except OSError:
            return None
        fields = stat.rsplit(")", 1)[-1].split()
        return None if fields[0] == "Z" else fields[19]
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return None
    except PermissionError:
        pass
    return str(pid)


def this_process() -> dict[str, Any]:
    """The running process as a trial records it: host, pid, a token telling a reused pid apart."""
    pid = os.getpid()
    return {"host": socket.gethostname(), "pid": pid, "token": _process_token(pid)}


def reap_dead_trials(study: optuna.Study, before: datetime) -> list[int]:
    """Mark FAIL the RUNNING trials of ``study`` no live process will finish; their numbers.

    A trial that recorded a process on this host which is gone; or one that recorded none
    (created but never started by ``territory tune``) and started before ``before``.
    """
    from optuna.trial import TrialState

    host = socket.gethostname()
    failed = []
    for trial in study.get_trials(deepcopy=False, states=(TrialState.RUNNING,)):
        owner = trial.user_attrs.get("process")
        if owner is None:
            dead = trial.datetime_start is None or trial.datetime_start < before
            why = "no process recorded"
        elif owner.get("host") == host:
            dead = _process_token(int(owner["pid"])) != owner.get("token")
            why = f"process {owner['pid']} on {host} is gone"
        else:
            continue  # another machine's: its heartbeat tells
        if dead:
            study._storage.set_trial_user_attr(trial._trial_id, "failed", why)
            study._storage.set_trial_state_values(trial._trial_id, state=TrialState.FAIL)
            failed.append(trial.number)
    return failed


@dataclass(frozen=True)
class _Worker:
    """What one worker process needs to run trials of a study (picklable)."""

    storage: str
    space: str
    budget: Budget
    trials: int
    sampler_seed: int
    index: int
    deadline: float | None
    """``time.time()`` after which no new trial starts (None: no limit) [s]."""
    threads: int
    stride: int = 1
    """Workers sharing a grid: this one plays points ``index, index + stride, ...``."""


def _work_grid(worker: _Worker) -> int:
    """Play this worker's share of the space's grid points not yet in the study; how many.

    Each point is evaluated here and stored as a finished trial (Optuna's queue of enqueued
    trials can hand one point to two processes on SQLite; a fixed share cannot).
    """
    import optuna
    from optuna.distributions import FloatDistribution
    from optuna.trial import FrozenTrial, TrialState

    optuna.logging.set_verbosity(optuna.logging.WARNING)
    space = SPACES[worker.space]
    study = optuna.load_study(study_name=space.name, storage=open_storage(worker.storage))
    dists = {p.name: FloatDistribution(p.low, p.high, log=p.log) for p in space.params}
    played = {
        tuple(t.params[n] for n in space.names)
        for t in study.get_trials(deepcopy=False, states=(TrialState.COMPLETE,))
    }
    ran = 0
    for k in range(worker.index, len(space.grid), worker.stride):
        point = {n: float(space.grid[k][n]) for n in space.names}
        if tuple(point.values()) in played:
            continue
        if worker.deadline is not None and time.time() > worker.deadline:
            break
        began = datetime.now()
        value = evaluate(space, point, space.seeds, worker.budget, worker.threads).value
        study.add_trial(
            FrozenTrial(
                number=0,  # the storage numbers it
                state=TrialState.COMPLETE,
                value=value,
                datetime_start=began,
                datetime_complete=datetime.now(),
                params=point,
                distributions=dists,
                user_attrs={"process": this_process(), "worker": worker.index, "grid_point": k},
                system_attrs={},
                intermediate_values={},
                trial_id=0,
            )
        )
        ran += 1
        took = (datetime.now() - began).total_seconds()
        sys.stderr.write(
            f"tune {space.name}: grid point {k} = {value:.4f} in {took:.1f} s "
            f"(worker {worker.index})\n"
        )
        sys.stderr.flush()
    return ran


def _work(worker: _Worker) -> int:
    """Run trials until the study holds ``worker.trials`` COMPLETE ones; how many ran here."""
    import optuna
    from optuna.study import MaxTrialsCallback
    from optuna.trial import TrialState

    optuna.logging.set_verbosity(optuna.logging.WARNING)
    space = SPACES[worker.space]
    sampler = optuna.samplers.TPESampler(seed=worker.sampler_seed)
    study = optuna.load_study(
        study_name=space.name, storage=open_storage(worker.storage), sampler=sampler
    )
    ran = 0

    def objective(trial) -> float:
        nonlocal ran
        trial.set_user_attr("process", this_process())
        trial.set_user_attr("worker", worker.index)
        # Trials started at once by several workers may together exceed the budget: the
        # later-numbered ones give way (a surplus trial is closed PRUNED, unplayed).
        taken = study.get_trials(deepcopy=False, states=(TrialState.COMPLETE, TrialState.RUNNING))
        ahead = [t for t in taken if t.state == TrialState.COMPLETE or t.number < trial.number]
        if len(ahead) >= worker.trials:
            trial.set_user_attr("surplus", True)
            study.stop()
            raise optuna.TrialPruned("the budget of trials is taken")
        params = {
            p.name: trial.suggest_float(p.name, p.low, p.high, log=p.log) for p in space.params
        }
        ran += 1
        return evaluate(space, params, space.seeds, worker.budget, worker.threads).value

    def report(study, trial) -> None:
        if trial.state != TrialState.COMPLETE:
            return
        complete = study.get_trials(deepcopy=False, states=(TrialState.COMPLETE,))
        best = min(complete, key=lambda t: t.value)
        took = (trial.datetime_complete - trial.datetime_start).total_seconds()
        sys.stderr.write(
            f"tune {space.name}: trial {trial.number} = {trial.value:.4f} in {took:.1f} s "
            f"(worker {worker.index}); best {best.value:.4f} (trial {best.number}); "
            f"{len(complete)} / {worker.trials} complete\n"
        )
        sys.stderr.flush()

    timeout = None
    if worker.deadline is not None:
        timeout = worker.deadline - time.time()
        if timeout <= 0:
            return 0
    study.optimize(
        objective,
        timeout=timeout,
        # Stop once the COMPLETE trials, with those running now, make the budget.
        callbacks=[
            report,
            MaxTrialsCallback(worker.trials, (TrialState.COMPLETE, TrialState.RUNNING)),
        ],
        catch=(),
        gc_after_trial=False,
    )
    return ran


# -- the search --------------------------------------------------------------------------------


def prepare_tune(
    space: str,
    out: str | Path,
    *,
    trials: int | None = None,
    storage: str | None = None,
    resume: bool = False,
    runs: int | None = None,
    epochs: int | None = None,
    starts: int | None = None,
    seed: int = 0,
    timeout: float | None = None,
    grid: bool = False,
) -> tuple[Space, str, Budget]:
    """Check a search's settings before anything is written: ``(space, storage URL, budget)``.

    Raises :class:`ConfigError` naming the option: a bad value, an ``out`` or a storage that
    already holds the study without ``resume`` (or none with it), a budget other than the
    stored study's, a budget option for the online space.
    """
    check_choice("--space", space, SPACES)
    chosen = SPACES[space]
    if trials is not None:
        check_int("--trials", trials, 1, MAX_TRIALS)
    if grid and not chosen.grid:
        raise ConfigError(
            f"--grid: --space {space} has no grid (its setting was chosen by the sampler's search)"
        )
    if grid and trials is not None:
        raise ConfigError(f"--trials: --grid plays the grid's {len(chosen.grid)} points")
    check_int("--seed", seed, 0, MAX_TUNE_SEED)
    if timeout is not None:
        check_number("--timeout", timeout, 0.0, low_open=True)
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise ConfigError(f"--out: {out} exists and is not a directory")
    url = check_storage(storage or default_storage(out))
    given = {"runs": runs, "epochs": epochs, "starts": starts}
    if chosen.kind == "online":
        for name, value in given.items():
            if value is not None:
                raise ConfigError(
                    f"--{name}: not with --space {space} (a trial plays {ONLINE_GAMES} online "
                    "games a seed)"
                )
    exists = study_exists(url, chosen.name)
    if not resume:
        held = [f for f in (STORAGE_FILE, FILES["summary"]) if (out / f).exists()]
        if exists or held:
            where = (
                f"{out} already holds a tune study ({', '.join(held)})"
                if held
                else (f"{shown_storage(url)} already holds the study {chosen.name!r}")
            )
            flag = "--out" if held else "--storage"
            raise ConfigError(f"{flag}: {where}; continue it with --resume, or give another {flag}")
        return chosen, url, Budget(**{k: v for k, v in given.items() if v is not None}, grid=grid)
    if not exists:
        raise ConfigError(
            f"--resume: {shown_storage(url)} holds no study {chosen.name!r}; nothing to resume"
        )
    import optuna

    stored = optuna.load_study(study_name=chosen.name, storage=open_storage(url)).user_attrs
    stored_budget = {**asdict(Budget()), **stored.get("budget", {})}
    if grid and not stored_budget["grid"]:
        raise ConfigError(f"--grid: the study {chosen.name!r} was run by the sampler, not the grid")
    for name, value in given.items():
        if value is not None and value != stored_budget[name]:
            raise ConfigError(
                f"--{name}: the study {chosen.name!r} was run with --{name} "
                f"{stored_budget[name]}, got {value} (trials of other budgets do not compare)"
            )
    return chosen, url, Budget(**stored_budget)


def tune(
    space: str,
    out: str | Path,
    *,
    trials: int | None = None,
    timeout: float | None = None,
    workers: int | None = None,
    seed: int = 0,
    storage: str | None = None,
    resume: bool = False,
    runs: int | None = None,
    epochs: int | None = None,
    starts: int | None = None,
    grid: bool = False,
    log: TextIO | None = None,
) -> dict[str, Any]:
    """Run (or continue) the search ``space`` into ``out``; returns what ``tune.json`` holds.

    ``trials``: COMPLETE trials the study must hold (default 40; with ``grid``, the space's
    grid points, each played once, instead of the sampler's); ``timeout`` [s]: no trial starts after
    it; ``workers``: processes running trials at once (default: all cores); ``seed``: the TPE
    sampler's (worker ``i``: ``seed + i``); ``storage``: an SQLAlchemy URL (default
    ``sqlite:///OUT/tune.db``); ``runs``, ``epochs``, ``starts``: the budget of a trial
    (:class:`Budget`; a resumed study keeps its own). Progress goes to ``log`` (stderr).
    """
    import optuna
    from optuna.trial import TrialState

    log = log or sys.stderr
    started = time.time()
    since = datetime.now()
    chosen, url, budget = prepare_tune(
        space,
        out,
        trials=trials,
        storage=storage,
        resume=resume,
        runs=runs,
        epochs=epochs,
        starts=starts,
        seed=seed,
        timeout=timeout,
        grid=grid,
    )
    trials = len(chosen.grid) if budget.grid else (trials or DEFAULT_TRIALS)
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    cores = os.cpu_count() or 1
    with atomic.exclusive_dir(out, "a tune study"):
        optuna.logging.set_verbosity(optuna.logging.WARNING)
        db = open_storage(url)
        if resume:
            study = optuna.load_study(study_name=chosen.name, storage=db)
        else:
            study = optuna.create_study(study_name=chosen.name, storage=db, direction="minimize")
            study.set_user_attr("budget", asdict(budget))
            study.set_user_attr("space", chosen.name)
        for number in reap_dead_trials(study, since):
            log.write(f"tune {chosen.name}: trial {number} was left RUNNING: marked FAIL\n")
        done = len(study.get_trials(deepcopy=False, states=(TrialState.COMPLETE,)))
        n = max(1, min(workers or cores, trials - done))
        deadline = None if timeout is None else time.time() + timeout
        if done < trials:
            log.write(
                f"tune {chosen.name}: {done} / {trials} trials complete; running the rest on "
                f"{n} worker{'s' if n > 1 else ''}\n"
            )
            tasks = [
                _Worker(
                    url, chosen.name, budget, trials, seed + i, i, deadline, max(1, cores // n), n
                )
                for i in range(n)
            ]
            for _ in run_tasks(_work_grid if budget.grid else _work, tasks, n):
                pass
        summary = _finish(study, chosen, url, budget, trials, seed, n, cores, log)
        summary["wall_s"] = time.time() - started
        _write_outputs(out, study, chosen, summary)
    return summary


def _finish(study, space, url, budget, trials, seed, workers, cores, log) -> dict[str, Any]:
    from optuna.trial import TrialState

    all_trials = study.get_trials(deepcopy=False)
    states = [t.state for t in all_trials]
    complete = [t for t in all_trials if t.state == TrialState.COMPLETE]
    if not complete:
        raise ConfigError(
            f"--timeout: no trial of {space.name!r} completed in time; --resume continues"
        )
    best = min(complete, key=lambda t: (t.value, t.number))
    shipped = space.shipped()
    eval_seeds = EVALUATION_SEEDS[:EVALUATION_COUNT]
    log.write(f"tune {space.name}: re-running the best trial and the shipped setting\n")
    # The shipped setting's figures are kept with the study, under the whole setting they were
    # measured on: a preset changed since (its epochs, say) is measured again on --resume.
    setting = repr(space.build(shipped))
    cached = study.user_attrs.get("shipped")
    if cached is None or cached.get("setting") != setting:
        shipped_tuning = evaluate(space, shipped, space.seeds, budget, cores).value
        shipped_eval = evaluate(space, shipped, eval_seeds, budget, cores).summary()
        cached = {"tuning_value": shipped_tuning, "evaluation": shipped_eval, "setting": setting}
        study.set_user_attr("shipped", cached)
    best_eval = evaluate(space, best.params, eval_seeds, budget, cores).summary()
    durations = [
        (t.datetime_complete - t.datetime_start).total_seconds()
        for t in all_trials
        if t.datetime_complete is not None and t.datetime_start is not None
    ]
    return {
        "space": space.name,
        "what": space.what,
        "learner": space.learner,
        "kind": space.kind,
        "shipped_preset": SHIPPED_PRESET[space.name],
        "study": space.name,
        "storage": shown_storage(url),
        "trials_requested": trials,
        "trials_complete": len(complete),
        "trials_failed": states.count(TrialState.FAIL),
        "trials_pruned": states.count(TrialState.PRUNED),
        "trials_running": states.count(TrialState.RUNNING),
        "budget": _budget_dict(space, budget),
        "tuning_seeds": list(space.seeds),
        "evaluation_seeds": list(eval_seeds),
        "space_params": [asdict(p) for p in space.params],
        "best": {"trial": best.number, "params": dict(best.params), "tuning_value": best.value},
        "shipped": {"params": shipped, "tuning_value": cached["tuning_value"]},
        "evaluation": {
            "best": best_eval,
            "shipped": cached["evaluation"],
            # Table by table (or session by session): the same seeds, simulation streams and
            # start pairs, so the pair differs only by the parameters.
            "difference": _paired(best_eval, cached["evaluation"]),
        },
        "sampler": (
            {"name": "grid", "points": len(space.grid)}
            if budget.grid
            else {"name": "TPESampler", "seed": seed, "worker_seeds": "seed + worker index"}
        ),
        "workers": workers,
        "trials_wall_s": float(sum(durations)),
        "files": dict(FILES),
    }


def _paired(best: dict[str, Any], shipped: dict[str, Any]) -> dict[str, Any]:
    diff = np.asarray(best["values"]) - np.asarray(shipped["values"])
    return {"what": "best minus shipped, paired", **mean_interval(diff.ravel())}


def _budget_dict(space: Space, budget: Budget) -> dict[str, Any]:
    if space.kind == "online":
        return {"games": ONLINE_GAMES, "last": ONLINE_TAIL}
    return asdict(budget)


def trials_csv(study: optuna.Study, space: Space) -> str:
    """``trials.csv``: number, state, value, every parameter, duration [s] of every trial.

    A grid whose points carry their own epochs adds an ``epochs`` column after the parameters.
    """
    buf = io.StringIO()
    writer = csv.writer(buf, lineterminator="\n")
    own_epochs = study.user_attrs.get("budget", {}).get("grid", False) and space.grid_has_epochs
    extra = ["epochs"] if own_epochs else []
    writer.writerow(["number", "state", "value", *space.names, *extra, "duration_s"])
    for t in study.get_trials(deepcopy=False):
        took = ""
        if t.datetime_complete is not None and t.datetime_start is not None:
            took = f"{(t.datetime_complete - t.datetime_start).total_seconds():.3f}"
        value = "" if t.value is None else repr(float(t.value))
        row = [repr(float(t.params[n])) if n in t.params else "" for n in space.names]
        if own_epochs:
            row.append(str(space.grid_epochs(t.params) or "") if t.params else "")
        writer.writerow([t.number, t.state.name, value, *row, took])
    return buf.getvalue()


def plot_history(study: optuna.Study, summary: dict[str, Any], path: Path) -> None:
    """``history.png``: each complete trial's objective, the running best, the shipped value."""
    from optuna.trial import TrialState

    from sim.plotting import finish_axes, new_figure, save_figure

    complete = sorted(
        study.get_trials(deepcopy=False, states=(TrialState.COMPLETE,)), key=lambda t: t.number
    )
    numbers = np.array([t.number for t in complete])
    values = np.array([t.value for t in complete])
    fig = new_figure(7.0, 4.5, constrained=False)
    ax = fig.add_subplot()
    ax.plot(numbers, values, "o", ms=4, color="tab:blue", label="trial")
    ax.step(numbers, np.minimum.accumulate(values), where="post", color="tab:red", label="best")
    shipped = summary["shipped"]["tuning_value"]
    ax.axhline(
        shipped, color="tab:green", ls="--", lw=1.0, label=f"{summary['shipped_preset']} (shipped)"
    )
    seeds = ", ".join(str(s) for s in summary["tuning_seeds"])
    finish_axes(
        ax,
        "trial",
        f"objective: {SPACES[summary['space']].objective}",
        f"territory tune --space {summary['space']}: tuning seeds {seeds}",
    )
    save_figure(fig, path)


def _write_outputs(out: Path, study, space: Space, summary: dict[str, Any]) -> None:
    summary["files"] = {k: str(out / v) for k, v in FILES.items()}
    atomic.write_text(out / FILES["trials"], trials_csv(study, space))
    plot_history(study, summary, out / FILES["history"])
    atomic.write_json(out / FILES["summary"], summary)


def summary_lines(summary: dict[str, Any]) -> list[str]:
    """The plain-text report: the best parameters and both evaluation re-runs."""
    b = summary["budget"]
    if summary["kind"] == "online":
        budget = f"{b['games']} online games a seed, the last {b['last']} scored"
    else:
        own = b.get("grid") and SPACES[summary["space"]].grid_has_epochs
        epochs = "a grid point's epochs" if own else f"{b['epochs']} epochs"
        budget = f"{b['runs']} runs x {epochs} a seed, {b['starts']} starts a table"
    seeds = ", ".join(str(s) for s in summary["tuning_seeds"])
    best, shipped = summary["best"], summary["shipped"]
    lines = [
        f"tune {summary['space']}: {summary['trials_complete']} / {summary['trials_requested']} "
        f"trials complete ({summary['trials_failed']} failed); tuning seeds {seeds}; {budget}; "
        f"{summary['wall_s']:.0f} s",
        f"  best trial {best['trial']}: {best['tuning_value']:.4f} on the tuning seeds "
        f"(shipped {summary['shipped_preset']}: {shipped['tuning_value']:.4f})",
    ]
    if summary["trials_complete"] < summary["trials_requested"]:
        lines.append("  stopped before the budget (--timeout): --resume continues the study")
    width = max(len(n) for n in best["params"])
    for name, value in best["params"].items():
        # Six significant digits: a decay of 0.99995 must not print as 1.
        lines.append(f"    {name:<{width}} = {value:.6g}  (shipped {shipped['params'][name]:.6g})")
    ev = summary["evaluation"]
    eval_seeds = ", ".join(str(s) for s in summary["evaluation_seeds"])
    unit = "sessions" if summary["kind"] == "online" else "tables"
    lines.append(f"  evaluation on seeds {eval_seeds} (mean +- 95 % half width over the {unit}):")
    label = f"shipped {summary['shipped_preset']}"
    mine = f"best (trial {best['trial']})"
    width = max(len(label), len(mine))
    lines.append(f"    {mine:<{width}} : {format_interval(ev['best'], 3)}")
    lines.append(f"    {label:<{width}} : {format_interval(ev['shipped'], 3)}")
    diff = format_interval(ev["difference"], 3)
    lines.append(f"    best - shipped, {unit[:-1]} by {unit[:-1]}: {diff}")
    lines.append(f"  wrote {Path(summary['files']['summary']).parent}/")
    return lines
