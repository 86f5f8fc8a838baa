"""``territory reproduce``: the whole paper in one command, with a report beside the paper.

Stages (each writes into its own sub-directory of ``out``):

1. ``train-optimal/``, ``train-irrational/``: the kinematic train-test study (Algorithm 2),
   10 simulations of 400 epochs per guard, with the reach test (paper 6, Figs. 8-14); beside
   it ``train-GUARD-tuned-fql/`` and ``train-GUARD-improved/``, the other presets (the best
   FQL schedule and the actor-critic), the actor-critic's median table also on the robots.
2. ``sim-to-real/``: **every** table of both studies played greedily for 10 games on the
   kinematic model, on the robots under the referee's centre-distance rule (calibrated and
   uncalibrated drive) and on the robots under the touch rule; the NE invader on the same
   setups (paper 7.1, Figs. 16/17 for the median run's table).
3. ``online-*/``: replicate online sessions (paper 7.2, Figs. 18-21), 5 per setup: from a zero
   table with the paper's schedule vs both guards on the robots and on the model, under the
   touch rule (3 each), fine-tuned from the median run's table on the robots, and the
   actor-critic (the ``improved`` online preset) from a fresh table on the robots and the model.
   Each set draws its sessions in one figure; the sessions write their games, tables and
   summaries but no figures of their own.
4. ``beyond/``: beyond the paper (:mod:`learning.experiments.paper.beyond`): learning
   guards against the NE and straight invaders (every actor-critic guard table also on the
   robots), the learned guards judged on the test and arena starts against ``ne`` and
   ``ne-r``, both sides learning with each side's exploitability and NashConv on the test and
   arena starts, the regret to the best analytic invader on the contested starts of invaders
   trained on the paper's region and on the arena, and the radius-aware pair beside the
   paper's.
5. ``report.md`` (every table and figure, the learning curves of every preset, and which
   paper figures the simulation reproduces) and ``report.json``.

Stages 2 and 3 share one pool of worker processes (:mod:`learning.train.pool`), longest tasks
first. An interrupted reproduction continues where it stopped: the studies rewrite the same numbers,
finished evaluations are reused from ``sim-to-real/units/``, sessions resume from their
checkpoints. ``quick`` shrinks every stage.
"""

from __future__ import annotations

import math
import os
import textwrap
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np

from learning.experiments.infra.executor import check_executor, executor_session, run_units
from learning.experiments.infra.progress import Stages
from learning.experiments.online.config import (
    ONLINE_AC_SCHEDULE,
    ONLINE_PRESETS,
    SessionConfig,
)
from learning.experiments.online.replicates import (
    ReplicateSet,
    SessionTask,
    draw_replicates,
    game_counters,
    play_session,
    share_counters,
)
from learning.experiments.paper import sim_to_real as s2r
from learning.experiments.paper.beyond import beyond_rows, run_beyond
from learning.experiments.paper.claims import check_claims
from learning.experiments.runs.train_outputs import prepare_training_dir, write_training
from learning.facl import FACLConfig
from learning.presets import EVALUATION_SEED, check_held_out, preset
from learning.train.run import run_training
from sim.physics import PhysicsParams, TrackerParams
from sim.physics.mujoco.world import import_mujoco
from sim.plotting import finish_axes, new_figure, save_figure
from sim.util import atomic
from sim.util.stats import compact_interval as _ci
from sim.util.stats import mean_interval, sample_sd
from sim.util.validate import ConfigError

PAPER = {
    "ne_optimal": "3.96",
    "fql_optimal": "4.43",
    "gap": "+0.27 (4.43 -> 4.7)",
    "reach_test": "10 / 10",
    "fql_irrational": "converges to reaching",
    "robots_optimal": "4.7 +- 0.5 sd",
    "robots_irrational": "always reached (< 2)",
    "online_optimal": "3.82 +- 0.23 sd",
    "online_irrational": "> 10 reached in a row by the end",
}
"""The paper's figures the report compares with."""


@dataclass(frozen=True)
class Budget:
    """How big each stage is."""

    runs: int = 10
    """Trained tables per guard (independent simulations) [-]."""
    epochs: int = 400
    """Epochs per simulation [-]."""
    eval_games: int = 10
    """Games per sim-to-real evaluation of a table [-]."""
    online_optimal: int = 100
    """Games of an online session vs the optimal guard [-]."""
    online_irrational: int = 50
    """Games of an online session vs the irrational guard [-]."""
    replicates: int = 5
    """Replicate sessions per online setup [-]."""
    touch_replicates: int = 3
    """Replicate sessions per online setup under the touch rule [-]."""
    br_seeds: int = 3
    """Best responses per co-learned run and side, for the exploitability [-]."""
    regret_starts: int | None = None
    """Starts of each judging set: the first N of ``arena`` and of ``contested`` for the regret
    and the learned guards (None: all) [-]."""
    anywhere_epochs: int | None = None
    """Epochs of each ``anywhere`` invader and guard (None: the presets' own budgets) [-]."""
    anywhere_runs: int = 5
    """Trained tables of the ``anywhere`` guard, whose runs are the longest [-]."""
    map_cells: int = 20
    """Cells a side of the regret and payoff maps [-]."""


FULL = Budget()
STAGE_SHARES = {
    "paper vs optimal": 1.0,
    "paper vs irrational": 0.3,
    "the other presets": 1.6,
    "sim-to-real and online": 51.3,
    "beyond the paper": 45.1,
    "report": 0.7,
}
"""Each stage's share of a whole reproduction's wall time [%], measured on seed 100 (1,156 s
on 2 cores: 12.1 and 3.0 s training, 18.8 s the other presets, 593 s the sim-to-real units
and online sessions, 522 s beyond the paper, about 8 s the report)."""
QUICK = Budget(
    runs=2,
    epochs=40,
    eval_games=2,
    online_optimal=5,
    online_irrational=4,
    replicates=2,
    touch_replicates=2,
    br_seeds=1,
    regret_starts=20,
    anywhere_epochs=40,
    anywhere_runs=2,
    map_cells=6,
)
"""``--quick``: every stage and every headline row, at a size that checks the pipeline in
about half a minute (its numbers are far too few draws to compare with the paper's)."""

WORLDS = {
    "robots": ("physics", PhysicsParams()),
    "model": ("kinematic", PhysicsParams()),
    "touch": ("physics", PhysicsParams(robot_contact="capture")),
}
"""Where online sessions run: the robots (centre-distance rule), the kinematic model (with
the same start jitter), the robots under the touch rule."""

NOISY = 0.02
"""Tracker position noise of the noisy-tracker sessions [m] (a UWB- or camera-like tracker)."""
TRACKERS = {
    "noisy": PhysicsParams(tracker=TrackerParams(position_noise=NOISY)),
    "filtered": PhysicsParams(tracker=TrackerParams(position_noise=NOISY, filter="kalman")),
}
"""The robots seen through a noisy tracker: the raw fixes, and the Kalman filter's estimate
(online vs the optimal guard only)."""


def session_sets(
    out: Path, budget: Budget, seed: int, tables: dict[str, str]
) -> dict[str, ReplicateSet]:
    """The online stage: ``{name: replicate set}``; ``tables[guard]`` is the median table."""
    sets = {}
    games = {"optimal": budget.online_optimal, "irrational": budget.online_irrational}
    for guard, n in games.items():
        for world, (backend, physics) in WORLDS.items():
            reps = budget.touch_replicates if world == "touch" else budget.replicates
            name = f"{world}-{guard}"
            config = SessionConfig(
                guard=guard, backend=backend, games=n, seed=seed, physics=physics
            )
            sets[name] = ReplicateSet(config, reps, out / f"online-{name}")
        for world, physics in TRACKERS.items() if guard == "optimal" else ():
            name = f"{world}-{guard}"
            config = SessionConfig(
                guard=guard, backend="physics", games=n, seed=seed, physics=physics
            )
            sets[name] = ReplicateSet(config, budget.touch_replicates, out / f"online-{name}")
        # The actor-critic's fresh actor heads for the territory (a prior FQL's zero table
        # lacks): the same sessions from a zero actor show what that prior is worth.
        zero = {"learner": "facl", "facl": FACLConfig(schedule=ONLINE_AC_SCHEDULE, init="zero")}
        name = f"improved-zero-robots-{guard}"
        config = SessionConfig(guard=guard, backend="physics", games=n, seed=seed, **zero)
        sets[name] = ReplicateSet(config, budget.replicates, out / f"online-{name}")
        for world in ("robots", "model"):
            backend, physics = WORLDS[world]
            name = f"improved-{world}-{guard}"
            config = SessionConfig(
                guard=guard,
                backend=backend,
                games=n,
                seed=seed,
                physics=physics,
                **ONLINE_PRESETS["improved"],
            )
            sets[name] = ReplicateSet(config, budget.replicates, out / f"online-{name}")
        name = f"finetune-{guard}"
        config = SessionConfig(
            guard=guard,
            backend="physics",
            games=n,
            seed=seed,
            schedule="finetune",
            qtable_init=tables[guard],
        )
        sets[name] = ReplicateSet(config, budget.replicates, out / f"online-{name}")
    return sets


def run_reproduce(
    out: Path,
    quick: bool = False,
    seed: int = EVALUATION_SEED,
    log: Callable[[str], None] | None = None,
    budget: Budget | None = None,
    workers: int | None = None,
    executor: str = "process",
    address: str | None = None,
) -> dict[str, Any]:
    """Run every stage into ``out``; return the report (also written as report.json/.md).

    ``budget`` overrides the stage sizes (``quick`` picks :data:`QUICK`, else :data:`FULL`);
    stages 2 and 3 run on ``executor`` (:mod:`learning.experiments.infra.executor`), ``workers``
    at once (default: all cores); ``address``: a Ray cluster. ``seed`` roots every draw; the
    default is held out from every search that chose a preset (:mod:`learning.presets`), and
    the report says which presets another seed tuned.
    """
    check_executor(executor, address)
    with executor_session(executor, workers, address):
        return _reproduce(out, quick, seed, log, budget, workers, executor)


def _reproduce(
    out: Path,
    quick: bool,
    seed: int,
    log: Callable[[str], None] | None,
    budget: Budget | None,
    workers: int | None,
    executor: str,
) -> dict[str, Any]:
    budget = budget or (QUICK if quick else FULL)
    quick = quick or budget != FULL
    out = Path(out).resolve()  # stored evaluations name their tables by absolute path
    stages = Stages(STAGE_SHARES)
    say = log or stages.write
    started = time.perf_counter()
    out.mkdir(parents=True, exist_ok=True)
    report: dict[str, Any] = {"quick": quick, "seed": seed, "budget": asdict(budget)}
    report["tuned_on_seed"] = check_held_out(seed, ("paper", *VARIANTS))
    if report["tuned_on_seed"]:
        say(
            f"note: seed {seed} chose the {', '.join(report['tuned_on_seed'])} preset(s): "
            f"their figures are not held out (the default seed {EVALUATION_SEED} is)"
        )
    with atomic.exclusive_dir(out, "a reproduction"):
        studies = {}
        for k, guard in enumerate(("optimal", "irrational"), start=1):
            t = time.perf_counter()
            size = f"{budget.runs} x {budget.epochs}"
            say(f"[{k}/4] kinematic training vs the {guard} guard ({size})")
            stages.start(f"paper vs {guard}")
            config = preset("paper", guard=guard, runs=budget.runs, epochs=budget.epochs, seed=seed)
            directory = out / f"train-{guard}"
            prepare_training_dir(directory, config, force=False)
            trained = run_training(config, workers=workers, progress=stages.advance_by)
            studies[guard] = write_training(trained, directory)
            s = studies[guard]
            say(f"      final test payoff {s['mean']:.3f} +- {s['std']:.3f} sd, {_took(t)}")
        report["studies"] = studies
        stages.start("the other presets")
        report["learners"] = _train_learners(out, budget, seed, workers, say)
        stages.start("sim-to-real and online")
        report.update(
            _evaluate_and_learn(out, budget, seed, studies, workers, executor, say, stages.advance)
        )
        stages.start("beyond the paper")
        report["beyond"] = _beyond(out, budget, seed, report, workers, say)
        stages.start("report")
        say("[4/4] writing report.md and report.json")
        report["headline"] = headline(report)
        report["checks"] = check_claims(report)
        report["wall_s"] = time.perf_counter() - started
        atomic.write_json(out / "report.json", report)
        plot_online_comparison(out / "online-comparison.png", report)
        plot_online_learners(out / "online-learners.png", report)
        plot_learning_curves(out / "learning-curves.png", out)
        atomic.write_text(out / "report.md", render_markdown(report))
        stages.finish()
    return report


VARIANTS = ("tuned-fql", "improved")
"""The presets trained beside the paper's, on the model, for the learners' rows and figure."""


def _train_learners(
    out: Path,
    budget: Budget,
    seed: int,
    workers: int | None,
    say: Callable[[str], None],
) -> dict[str, Any]:
    """Every other shipped preset trained vs both guards; the ``improved`` median on the robots."""
    from learning.experiments.judge.evaluate import evaluate_table

    learners: dict[str, Any] = {}
    for name in VARIANTS:
        for guard in ("optimal", "irrational"):
            t = time.perf_counter()
            config = preset(name, guard=guard, runs=budget.runs, epochs=budget.epochs, seed=seed)
            directory = out / f"train-{guard}-{name}"
            prepare_training_dir(directory, config, force=False)
            result = run_training(config, workers=workers)
            summary = write_training(result, directory)
            if name == "improved":
                # The median table on the robots (centre rule), as the sim-to-real stage does.
                played = evaluate_table(
                    result.median_table(), guard, "physics", budget.eval_games, seed,
                    workers=workers or os.cpu_count() or 1,
                )  # fmt: skip
                summary["robots_median"] = played.summary()
            learners[f"{name}-{guard}"] = summary
            say(
                f"      {name} ({config.label}) vs the {guard} guard: final test payoff "
                f"{summary['mean']:.3f} +- {summary['std']:.3f} sd, {_took(t)}"
            )
    return learners


def _beyond(
    out: Path,
    budget: Budget,
    seed: int,
    report: dict[str, Any],
    workers: int | None,
    say: Callable[[str], None],
) -> dict[str, Any]:
    """Learning guards, both sides learning, starts anywhere (:mod:`.beyond`)."""
    say("      beyond the paper: learning guards, both sides learning, regret from anywhere")
    paper_tables = {
        "paper": report["studies"]["optimal"]["qtables"],
        "improved": report["learners"]["improved-optimal"]["qtables"],
    }
    return run_beyond(
        out / "beyond",
        budget.runs,
        budget.epochs,
        budget.eval_games,
        budget.br_seeds,
        budget.regret_starts,
        seed,
        paper_tables,
        workers or os.cpu_count() or 1,
        say,
        budget.anywhere_epochs,
        budget.map_cells,
        budget.anywhere_runs,
    )


def _took(start: float) -> str:
    return f"{time.perf_counter() - start:.1f} s"


def _evaluate_and_learn(
    out: Path,
    budget: Budget,
    seed: int,
    studies: dict[str, dict[str, Any]],
    workers: int | None,
    executor: str,
    say: Callable[[str], None],
    progress: Callable[[float], None] = lambda fraction: None,
) -> dict[str, Any]:
    """Stages 2 and 3 on one pool: sim-to-real units and replicate sessions.

    ``progress(fraction)`` hears the share of the pool's tasks finished [-].
    """
    t = time.perf_counter()
    s2r_dir = out / "sim-to-real"
    tables = {g: s["qtables"] for g, s in studies.items()}
    median = {g: s["median_run"] for g, s in studies.items()}
    units = s2r.units(tables, median, budget.eval_games, seed, s2r_dir, _setups(say))
    done = {u.key: r for u in units if (r := s2r.cached(s2r_dir, u)) is not None}
    sets = session_sets(out, budget, seed, {g: tables[g][median[g]] for g in tables})
    sessions: list[SessionTask] = []
    owner: dict[str, str] = {}  # session directory -> the name of its replicate set
    for name, batch in sets.items():
        resume = (batch.out / "replicates.json").is_file()
        batch.check(resume)
        batch.out.mkdir(parents=True, exist_ok=True)
        batch.start()
        # Each set's figure draws all its sessions (and the report all sets): the sessions'
        # own figures, a third of a short session's time, are not drawn.
        tasks_of_set = batch.tasks(first_slot=len(sessions), figures=False)
        owner.update((task.out, name) for task in tasks_of_set)
        sessions += tasks_of_set
    todo = [u for u in units if u.key not in done]
    physics_games = sum(u.games for u in todo if u.setup in s2r.PHYSICS_SETUPS)
    say(
        f"[3/4] sim-to-real: {len(units)} evaluations of {budget.eval_games} games "
        f"({len(done)} stored); online: {len(sessions)} sessions in {len(sets)} sets, "
        f"{physics_games} physics evaluation games to play"
    )
    tasks: list[Any] = sorted(sessions, key=_session_cost, reverse=True) + todo
    counters = game_counters(max(1, len(sessions)))
    finished: dict[str, dict[int, dict[str, Any]]] = {name: {} for name in sets}
    results = run_units(
        _run_task,
        tasks,
        executor,
        workers,
        lost="; finished evaluations and sessions are kept: run again to continue",
        initializer=share_counters,
        initargs=(counters,),
    )
    for count, (i, result) in enumerate(results, start=1):
        progress(count / len(tasks))
        task = tasks[i]
        if isinstance(task, s2r.Unit):
            s2r.store(s2r_dir, result)
            done[task.key] = result
            if len(done) == len(units):
                say(f"      sim-to-real done, {_took(t)}")
            continue
        name = owner[task.out]
        finished[name][task.replicate] = result
        if len(finished[name]) == sets[name].replicates:
            level = mean_interval(np.mean(r["payoffs"][-20:]) for r in finished[name].values())
            say(
                f"      online {name}: last 20 {level['mean']:.3f} +- "
                f"{level['half_width'] or 0:.3f} over {level['n']} sessions, {_took(t)}"
            )
    summary = s2r.summarise([done[u.key] for u in units], median)
    atomic.write_text(s2r_dir / "tables.csv", s2r.tables_csv_text(summary))
    s2r.plot_gaps(s2r_dir / "gaps.png", summary)
    online = {}
    for name, batch in sets.items():
        reference = _reference(summary, batch.config)
        result = replace(batch, reference_level=reference).finish(finished[name])
        online[name] = {**result.summary, "dir": str(batch.out)}
    return {"sim_to_real": summary, "online": online}


def _setups(say: Callable[[str], None]) -> tuple[str, ...]:
    # Every setup; the MuJoCo robots only where MuJoCo is installed (the test extra has it).
    try:
        import_mujoco()
    except ConfigError as err:
        say(f"      {err}: the sim-to-sim setup is left out")
        return tuple(k for k in s2r.SETUPS if k != "physics-mujoco")
    return tuple(s2r.SETUPS)


def _run_task(task: s2r.Unit | SessionTask) -> dict[str, Any]:
    if isinstance(task, s2r.Unit):
        return s2r.evaluate_unit(task)
    return play_session(task)


def _session_cost(task: SessionTask) -> float:
    # A physics game costs several kinematic ones; games under the touch rule end earlier.
    c = task.config
    per_game = 1.0 if c.backend == "physics" else 0.15
    if c.physics.robot_contact == "capture":
        per_game *= 0.6
    return c.games * per_game


def _reference(summary: dict[str, Any], config: SessionConfig) -> float | None:
    # The median table's frozen level on the set's own world (the model's with the sessions'
    # start jitter; the noisy-tracker sets' on the default robots).
    if config.backend == "kinematic":
        setup = s2r.REFERENCE
    else:
        setup = "physics-touch" if config.physics.robot_contact == "capture" else "physics"
    entry = summary["guards"].get(config.guard, {}).get(setup)
    return None if entry is None or entry["median_table"] is None else entry["median_table"]["mean"]


# -- the report ------------------------------------------------------------------------------


def _pm(mean: float, std: float) -> str:
    return f"{mean:.2f} +- {std:.2f} sd"


LEGEND = (
    "a +- b sd: mean and sample standard deviation (ddof = 1) over games; a +- b (n=N): mean "
    "and the half width of its 95 % t interval over N independent draws (trained tables or "
    "sessions)."
)


HEADLINE_COLUMNS = ("result", "paper", "model", "robots", "robots, touch rule")
"""The headline's columns: the paper's figure, the model's, the robots' under either rule."""


@dataclass(frozen=True)
class HeadlineTopic:
    """One topic of the headline: its title, its rows and the figures it sits beside."""

    title: str
    rows: list[dict[str, str]]
    figures: tuple[str, ...] = ()
    """Paths of the figures in the report's directory, as report.md links them."""


def headline(report: dict[str, Any]) -> list[dict[str, str]]:
    """The paper-vs-project table: paper, model, robots (centre rule), robots (touch rule)."""
    return [row for topic in headline_topics(report) for row in topic.rows]


def headline_topics(report: dict[str, Any]) -> list[HeadlineTopic]:
    """The headline's rows by topic, in the headline's order (report.md: a table a topic)."""
    so, si = report["studies"]["optimal"], report["studies"]["irrational"]
    st = report["sim_to_real"]
    go, gi = st["guards"]["optimal"], st["guards"]["irrational"]
    ne = st["ne"]["optimal"]
    on = report["online"]
    rows: list[tuple[str, str, str, str, str]] = []
    starts: list[tuple[str, tuple[str, ...], int]] = []

    def topic(title: str, *figures: str) -> None:
        starts.append((title, figures, len(rows)))

    topic(
        "The paper's results: training on the model (6), the tables on the robots (7.1)",
        "learning-curves.png",
        "sim-to-real/gaps.png",
    )

    def ne_cell(setup: str) -> str:
        e = ne[setup]
        return f"{e['mean']:.3f} +- {e['std']:.3f} sd"

    rows.append(
        (
            "NE invader vs optimal guard",
            PAPER["ne_optimal"],
            f"{so['ne_payoff']:.3f}",
            ne_cell("physics"),
            ne_cell("physics-touch"),
        )
    )
    final = mean_interval(so["final_payoffs"])
    rows.append(
        (
            f"FQL vs optimal guard, {so['runs']} trained tables",
            PAPER["fql_optimal"],
            _ci(final),
            _ci(go["physics"]["level"]),
            _ci(go["physics-touch"]["level"]),
        )
    )

    def gap_cell(entry: dict[str, Any]) -> str:
        return (
            f"{entry['gap']['mean']:+.2f} +- {entry['gap']['half_width'] or 0:.2f}; "
            f"{entry['within']} / {len(entry['gaps'])} within {s2r.WITHIN}"
        )

    rows.append(
        (
            "per table: robots minus model (same start jitter), vs optimal guard",
            PAPER["gap"],
            "-",
            gap_cell(go["physics"]),
            gap_cell(go["physics-touch"]),
        )
    )
    reach = so["reach_test"]
    rows.append(
        (
            "reach test from (7, 7), final tables",
            PAPER["reach_test"],
            f"{reach['reached']} / {reach['of']}",
            "-",
            "-",
        )
    )

    def kept(entry: dict[str, Any]) -> str:
        share = entry["reach_kept"]
        if entry["reaching_tables"] == 0 or math.isnan(share):
            return "no table reaches on the model"
        return f"the {entry['reaching_tables']} reach in {100 * share:.0f} % of games"

    rows.append(
        (
            "FQL vs irrational guard",
            PAPER["fql_irrational"],
            f"{si['runs_reaching']} / {si['runs']} tables reach",
            kept(gi["physics"]),
            kept(gi["physics-touch"]),
        )
    )

    def median(entry: dict[str, Any]) -> dict[str, Any]:
        return entry["median_table"]

    rows.append(
        (
            f"median table vs optimal guard, {median(go['physics'])['games']} games",
            PAPER["robots_optimal"],
            f"{median(go['kinematic'])['mean']:.2f}",
            _pm(median(go["physics"])["mean"], median(go["physics"])["std"]),
            _pm(median(go["physics-touch"])["mean"], median(go["physics-touch"])["std"]),
        )
    )

    def reached(e: dict[str, Any]) -> str:
        return f"{e['reached']} / {e['games']} reached ({e['mean']:.2f})"

    rows.append(
        (
            "median table vs irrational guard",
            PAPER["robots_irrational"],
            reached(median(gi["kinematic"])),
            reached(median(gi["physics"])),
            reached(median(gi["physics-touch"])),
        )
    )
    topic("Online learning on the robots (7.2)", "online-comparison.png")
    o = on["robots-optimal"]
    rows.append(
        (
            f"online vs optimal guard, last {o['last_n']} of {o['games']} games (zero table)",
            PAPER["online_optimal"],
            _ci(on["model-optimal"]["level"]),
            _ci(o["level"]),
            _ci(on["touch-optimal"]["level"]),
        )
    )

    def streaks(s: dict[str, Any]) -> str:
        return (
            f"{s['sessions_ending_on_a_streak_over_10']} / {s['replicates']} end > 10 in a row; "
            f"{s['reached']} / {s['reached_of']} reached"
        )

    o = on["robots-irrational"]
    rows.append(
        (
            f"online vs irrational guard, {o['games']} games (zero table)",
            PAPER["online_irrational"],
            streaks(on["model-irrational"]),
            streaks(o),
            streaks(on["touch-irrational"]),
        )
    )
    rows.append(
        (
            f"online vs optimal, {100 * NOISY:g} cm tracker noise: raw fixes; Kalman filter",
            "(not run)",
            "-",
            f"{_ci(on['noisy-optimal']['level'])}; {_ci(on['filtered-optimal']['level'])}",
            "-",
        )
    )
    f = on["finetune-optimal"]
    rows.append(
        (
            f"fine-tuned from the median table vs optimal, last {f['last_n']} games",
            "(not run)",
            "-",
            f"{_ci(f['level'])}; frozen {f['reference_level']:.2f}; {_frozen(f)}",
            "-",
        )
    )
    f = on["finetune-irrational"]
    rows.append(
        (
            f"fine-tuned from the median table vs irrational, {f['games']} games",
            "(not run)",
            "-",
            f"{f['reached']} / {f['reached_of']} reached; {_ci(f['level'])}; {_frozen(f)}",
            "-",
        )
    )
    topic("The other learners: the tuned FQL schedule, the actor-critic", "online-learners.png")
    rows.extend(_learner_rows(report))
    o = on["improved-robots-optimal"]
    rows.append(
        (
            f"actor-critic online (territory prior) vs optimal guard, last {o['last_n']} of "
            f"{o['games']} games",
            PAPER["online_optimal"],
            _ci(on["improved-model-optimal"]["level"]),
            _ci(o["level"]),
            "-",
        )
    )
    o = on["improved-robots-irrational"]
    rows.append(
        (
            f"actor-critic online (territory prior) vs irrational guard, {o['games']} games",
            PAPER["online_irrational"],
            streaks(on["improved-model-irrational"]),
            streaks(o),
            "-",
        )
    )
    o, oi = on["improved-zero-robots-optimal"], on["improved-zero-robots-irrational"]
    rows.append(
        (
            f"actor-critic online, zero actor (ablation): last {o['last_n']} vs optimal; "
            "vs irrational",
            "-",
            "-",
            f"{_ci(o['level'])}; {streaks(oi)}",
            "-",
        )
    )
    topic("Sim-to-sim: the MuJoCo robots beside the PyBullet ones")
    rows.extend(_sim_to_sim_rows(st))
    if "beyond" in report:
        topic(
            "Beyond the paper: the radius-aware pair, learning guards, both sides, regret",
            "beyond/guard-improved-ne/learning_curves.png",
            "beyond/guard-improved-ne/payoff_map.png",
            "beyond/guard-both/learning_curves.png",
            "beyond/guard-both/exploitability_curve.png",
            "beyond/regret_map-anywhere.png",
            "beyond/regret_map-anywhere-prior.png",
            "beyond/guard-anywhere-prior-ne/payoff_map.png",
            "beyond/guard-anywhere-ne/payoff_map.png",
        )
        rows.extend(beyond_rows(report["beyond"]))
    ends = [start for _, _, start in starts[1:]] + [len(rows)]
    return [
        HeadlineTopic(
            title, [dict(zip(HEADLINE_COLUMNS, row, strict=True)) for row in rows[a:b]], figures
        )
        for (title, figures, a), b in zip(starts, ends, strict=True)
        if b > a
    ]


def _sim_to_sim_rows(st: dict[str, Any]) -> list[tuple[str, str, str, str, str]]:
    """The MuJoCo robots beside the PyBullet ones (the same draws, game for game)."""
    setup = "physics-mujoco"
    on = st["guards"]["optimal"]
    if setup not in on:
        return []  # MuJoCo was not installed: the reproduction left the engine out
    ne = st["ne"]["optimal"]
    mj = {t["run"]: t["mean"] for t in on[setup]["tables"]}
    pb = {t["run"]: t["mean"] for t in on["physics"]["tables"]}
    between = [mj[run] - pb[run] for run in sorted(mj)]
    close = sum(abs(d) <= s2r.WITHIN for d in between)
    return [
        (
            "sim-to-sim, vs optimal guard: NE invader; every FQL table; per table MuJoCo "
            "minus PyBullet",
            "(one engine)",
            "-",
            f"MuJoCo: NE {_pm(ne[setup]['mean'], ne[setup]['std'])}; tables "
            f"{_ci(on[setup]['level'])}; per table {_ci(mean_interval(between))}, {close} / "
            f"{len(between)} within {s2r.WITHIN}",
            "-",
        )
    ]


def _frozen(s: dict[str, Any]) -> str:
    # How often the fine-tuning schedule froze the table: "no worse than frozen" is partly by
    # construction when it did.
    at = [g for g in s["frozen_at_game"] if g is not None]
    when = f" (from game {', '.join(map(str, at))})" if at else ""
    return f"frozen in {s['sessions_frozen']} / {s['replicates']} sessions{when}"


def _learner_rows(report: dict[str, Any]) -> list[tuple[str, str, str, str, str]]:
    """The other presets' rows: the best FQL schedule and the actor-critic (``improved``)."""
    learners = report["learners"]
    tuned, ac, aci = (
        learners[k] for k in ("tuned-fql-optimal", "improved-optimal", "improved-irrational")
    )
    robots, robots_i = ac["robots_median"], aci["robots_median"]
    reach = ac["reach_test"]
    return [
        (
            f"tuned-fql preset vs optimal guard, {tuned['runs']} trained tables",
            "-",
            _ci(mean_interval(tuned["final_payoffs"])),
            "-",
            "-",
        ),
        (
            f"actor-critic (improved) vs optimal guard, {ac['runs']} trained tables",
            "(not in the paper)",
            _ci(mean_interval(ac["final_payoffs"])),
            f"median table: {_pm(robots['mean'], robots['std'])}",
            "-",
        ),
        (
            "actor-critic: reach test from (7, 7); vs irrational guard",
            "-",
            f"{reach['reached']} / {reach['of']}; {aci['runs_reaching']} / {aci['runs']} reach",
            f"median table: {robots_i['reached']} / {robots_i['games']} reached",
            "-",
        ),
    ]


def render_markdown(report: dict[str, Any]) -> str:
    """``report.md``: the headline table, the checks, every stage's numbers and figures."""
    lines = ["# Guarding a territory: the paper reproduced", ""]
    if report["quick"]:
        lines += ["**Quick run**: reduced budget, not comparable with the paper.", ""]
    lines += [
        f"{LEGEND} *model*: the ideal kinematic unicycles; *robots*: the "
        "physics robots under the referee's rule (capture when the centres are within 2 "
        "units; the chassis pass through each other); *touch rule*: the chassis collide and a "
        "touch also counts as capture.",
        "",
    ]
    for topic in headline_topics(report):
        lines += [f"### {topic.title}", "", narrow_table(topic.rows, HEADLINE_COLUMNS), ""]
        lines += [f"![{f.removesuffix('.png')}]({f})" for f in topic.figures]
        lines += [""] if topic.figures else []
    lines += [
        "## What the simulation reproduces",
        "",
        "Every result of the paper, then the premises of its lab experiments, each judged by "
        "a tolerance of the project's rules (docs/rules.md §5). The tolerances were written "
        "after these figures were first measured and are kept fixed since (a figure outside "
        "one shows as not holding); where the paper gives no spread the tolerance is fixed, "
        "and close means within 0.5 everywhere. The interval is the 95 % t interval of the "
        "project's mean where it has one.",
        "",
        _table(
            [{**c, "holds": "yes" if c["holds"] else "**no**"} for c in report["checks"]],
            ("check", "paper", "value", "interval", "tolerance", "holds"),
        ),
        "",
        _seed_note(report),
        "",
        "## Kinematic training (paper 6)",
        "",
    ]
    for guard, s in report["studies"].items():
        base = f"train-{guard}"
        lines += [
            f"### vs the {guard} guard",
            "",
            f"{s['runs']} simulations x {s['epochs']} epochs, final test payoff "
            f"{_ci(mean_interval(s['final_payoffs']))}, NE benchmark {s['ne_payoff']:.3f}, "
            f"reach test {s['reach_test']['reached']} / {s['reach_test']['of']}, "
            f"{s['wall_s']:.1f} s.",
            "",
            f"![payoff curve]({base}/payoff_curve.png)",
            f"![first test epoch]({base}/first_test_epoch.png)",
            f"![final test epoch]({base}/final_test_epoch.png)",
            "",
        ]
    st = report["sim_to_real"]
    lines += [
        "## Sim-to-real, every table (paper 7.1)",
        "",
        f"Each table {report['budget']['eval_games']} games per setup; gap = robots minus "
        "model, per table, against the model with the robots' start jitter (the same draws: "
        "like for like; the headline uses it) and against the model from the exact starts; "
        "the jittered model's own gap is what the jitter alone costs. Every row: "
        "`sim-to-real/tables.csv`.",
        "",
        "![gaps](sim-to-real/gaps.png)",
        "",
    ]
    for guard, setups in st["guards"].items():
        rows = []
        for setup, e in setups.items():
            gap = "-" if "gap" not in e else _ci(e["gap"])
            exact = e.get("gap_exact_start")
            if setup == "kinematic-jitter":
                gap, exact = "-", e.get("gap")
            rows.append(
                {
                    "setup": setup,
                    "tables' level": _ci(e["level"]),
                    "gap, same jitter": gap,
                    "gap, exact starts": "-" if exact is None else _ci(exact),
                    f"within {s2r.WITHIN}": "-" if "within" not in e else f"{e['within']}",
                    "games reached": f"{e['reached']} / {e['games']}",
                    "NE invader": f"{st['ne'][guard][setup]['mean']:.3f}",
                }
            )
        lines += [f"### vs the {guard} guard", "", _table(rows, tuple(rows[0])), ""]
        lines += [f"![{setup}](sim-to-real/{setup}-{guard}/trajectories.png)" for setup in setups]
        lines.append("")
    lines += ["## Online learning (paper 7.2)", ""]
    rows = []
    for name, o in report["online"].items():
        reference = o.get("reference_level")
        rows.append(
            {
                "set": name,
                "learner": o["learner"],
                "schedule": o["schedule"] if o["learner"] == "fql" else "its online schedule",
                "sessions": str(o["replicates"]),
                # Sets of different lengths summarise different tails: one column for all.
                "level of the last games": f"{_ci(o['level'])} (last {o['last_n']})",
                "frozen median table": "-" if reference is None else f"{reference:.3f}",
                "reached": f"{o['reached']} / {o['reached_of']}",
                "streaks at the end": ", ".join(map(str, o["reached_streaks_at_end"])),
            }
        )
    lines += [_table(rows, tuple(rows[0])), ""]
    for name in report["online"]:
        lines.append(f"![{name}](online-{name}/payoff_per_game.png)")
    lines += ["", f"Wall time of the whole reproduction: {report['wall_s']:.1f} s."]
    return "\n".join(lines) + "\n"


def _seed_note(report: dict[str, Any]) -> str:
    tuned = report.get("tuned_on_seed") or []
    if not tuned:
        return (
            f"Seed {report['seed']}: held out from every search that chose a preset "
            "(`learning.presets.TUNING`)."
        )
    return (
        f"**Seed {report['seed']} chose the {', '.join(tuned)} preset(s)**: their rows are not "
        f"held out (the default seed {EVALUATION_SEED} is)."
    )


def plot_online_comparison(path: Path, report: dict[str, Any]) -> None:
    """Payoff per game vs each guard: the model, the robots, the touch rule, fine-tuning."""
    colours = {"model": "tab:gray", "robots": "tab:red", "touch": "tab:orange"}
    colours["finetune"] = "tab:purple"
    fig = new_figure(12.0, 4.6)
    for i, guard in enumerate(("optimal", "irrational"), start=1):
        ax = fig.add_subplot(1, 2, i)
        top = 0.0
        for world, colour in colours.items():
            o = report["online"][f"{world}-{guard}"]
            payoffs = [np.array(_payoffs(Path(d))) for d in o["sessions_dirs"]]
            mean = draw_replicates(ax, payoffs, colour, f"{world} ({o['schedule']})")
            top = max(top, float(mean.max()))
        ne = report["online"][f"robots-{guard}"]["ne_payoff"]
        ax.axhline(ne, color="k", ls="--", lw=1.0, label=f"NE invader, model ({ne:.2f})")
        # A three-session band is wide: keep the means in view, not the band's tails.
        ax.set_ylim(0.0, 1.15 * top)
        title = f"online learning vs the {guard} guard"
        finish_axes(ax, "game", "payoff [units]", title, rim=True)
    save_figure(fig, path)


def plot_online_learners(path: Path, report: dict[str, Any]) -> None:
    """Payoff per game on the robots, from a fresh table: the paper's FQL and the actor-critic."""
    sets = {"robots": ("paper FQL", "tab:red"), "improved-robots": ("actor-critic", "tab:green")}
    fig = new_figure(12.0, 4.6)
    for i, guard in enumerate(("optimal", "irrational"), start=1):
        ax = fig.add_subplot(1, 2, i)
        for prefix, (label, colour) in sets.items():
            o = report["online"][f"{prefix}-{guard}"]
            payoffs = [np.array(_payoffs(Path(d))) for d in o["sessions_dirs"]]
            draw_replicates(ax, payoffs, colour, f"{label} ({len(payoffs)} sessions)")
        ne = report["online"][f"robots-{guard}"]["ne_payoff"]
        ax.axhline(ne, color="k", ls="--", lw=1.0, label=f"NE invader, model ({ne:.2f})")
        title = f"online learning on the robots vs the {guard} guard"
        finish_axes(ax, "game", "payoff [units]", title, rim=True)
    save_figure(fig, path)


def plot_learning_curves(path: Path, out: Path) -> None:
    """Test payoff per epoch of every shipped preset vs each guard (mean and +-1 std band)."""
    import csv

    colours = {"paper": "tab:red", "tuned-fql": "tab:blue", "improved": "tab:green"}
    fig = new_figure(12.0, 4.6)
    for i, guard in enumerate(("optimal", "irrational"), start=1):
        ax = fig.add_subplot(1, 2, i)
        for name, colour in colours.items():
            suffix = "" if name == "paper" else f"-{name}"
            with open(out / f"train-{guard}{suffix}" / "test_payoffs.csv", newline="") as fh:
                rows = list(csv.DictReader(fh))
            runs = max(int(r["run"]) for r in rows) + 1
            curves = np.array([float(r["payoff"]) for r in rows]).reshape(runs, -1)
            mean, std = curves.mean(axis=0), sample_sd(curves, axis=0)
            epochs = np.arange(1, curves.shape[1] + 1)
            ax.fill_between(epochs, mean - std, mean + std, color=colour, alpha=0.15)
            ax.plot(epochs, mean, color=colour, lw=1.4, label=f"{name} (final {mean[-1]:.3f})")
        finish_axes(ax, "epoch", "test payoff [units]", f"training vs the {guard} guard", rim=True)
    save_figure(fig, path)


def _payoffs(session: Path) -> list[float]:
    import csv

    with open(session / "games.csv", newline="") as fh:
        return [float(row["payoff"]) for row in csv.DictReader(fh)]


REPORT_WIDTH = 100
"""Widest line of a table in report.md [characters]."""


def narrow_table(
    rows: list[dict[str, str]], columns: tuple[str, ...], width: int = REPORT_WIDTH
) -> str:
    """A Markdown table of ``rows`` no line of which is wider than ``width`` characters.

    Columns that hold only ``-`` are left out; a cell too long for its column's share of the
    width goes on in the rows below it (the other cells empty), each of its ``; `` parts on a
    line of its own, so a row reads down its cells.
    """
    columns = tuple(c for c in columns if any(str(r[c]) != "-" for r in rows))
    room = width - (3 * len(columns) + 1)  # "| " before each cell, " |" after the last
    share = {c: len(c) for c in columns}  # the header stays on one line
    need = {c: max(len(str(r[c])) for r in rows) - len(c) for c in columns}
    left = [c for c in columns if need[c] > 0]
    spare = room - sum(share.values())
    while left and spare > 0:  # a column that needs little takes it; the rest share the room
        fair = spare // len(left)
        fits = [c for c in left if need[c] <= fair]
        for c in fits or left:
            share[c] += need[c] if fits else fair
            spare -= need[c] if fits else fair
        left = [c for c in left if c not in fits] if fits else []

    def lines_of(cells: dict[str, str]) -> list[str]:
        wrapped = {c: _wrap(str(cells[c]), share[c]) for c in columns}
        depth = max(len(w) for w in wrapped.values())
        return [
            "| " + " | ".join(w[k] if k < len(w) else "" for w in wrapped.values()) + " |"
            for k in range(depth)
        ]

    head = ["| " + " | ".join(columns) + " |"]
    rule = "| " + " | ".join("---" for _ in columns) + " |"
    return "\n".join([*head, rule, *(line for r in rows for line in lines_of(r))])


def _wrap(text: str, width: int) -> list[str]:
    """``text`` in lines of at most ``width`` characters, a new line at each ``; `` part."""
    parts = text.split("; ")
    ends = [";"] * (len(parts) - 1) + [""]
    lines = [
        line
        for part, end in zip(parts, ends, strict=True)
        for line in textwrap.wrap(part + end, width, break_on_hyphens=False)
    ]
    return lines or [""]


def _table(rows: list[dict[str, str]], columns: tuple[str, ...]) -> str:
    head = "| " + " | ".join(columns) + " |\n| " + " | ".join("---" for _ in columns) + " |"
    body = ["| " + " | ".join(str(r[c]) for c in columns) + " |" for r in rows]
    return "\n".join([head, *body])


def headline_text(report: dict[str, Any]) -> str:
    """The headline table as aligned plain text (printed at the end of the command)."""
    rows = report["headline"]
    cols = list(rows[0])
    legend = [
        LEGEND,
        "robots: centre-distance capture, the chassis pass through each other; "
        "touch rule: a chassis contact is capture.",
        "",
    ]
    widths = [max(len(c), *(len(r[c]) for r in rows)) for c in cols]
    out = [*legend, "  ".join(c.ljust(w) for c, w in zip(cols, widths, strict=True))]
    out.append("  ".join("-" * w for w in widths))
    for r in rows:
        out.append("  ".join(r[c].ljust(w) for c, w in zip(cols, widths, strict=True)))
    return "\n".join(out)
