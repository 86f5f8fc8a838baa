"""The reproduction's stage beyond the paper: learning guards, both sides, starts anywhere.

:func:`run_beyond` trains and plays, on the same root seed as the rest of ``territory
reproduce`` (held out from every search that chose a preset):

- the radius-aware pair (docs/rules.md §2) beside the paper's NE pair, on the model and the
  radius-aware pair on the robots;
- learned guards (the actor-critic's ``improved`` schedule and FQL's ``paper`` schedule)
  against the NE invader, the actor-critic guard against the straight invader and the
  ``anywhere-prior`` guard (radius-aware frame, prior ``optimal-r``) and the ``anywhere``
  guard (global headings from a zero actor: no prior; its own budget and fewer runs, its CPU
  seconds a policy) from the arena, beside the optimal guard's payoff against the same
  invader; every actor-critic guard table (vs NE) also on the robots, beside the model with
  the robots' start jitter (the same draws: its sim-to-real gap);
- both sides learning (actor-critics): the co-learned payoff, how many co-learned test games
  were captures, each side's exploitability and NashConv on the test and arena starts (the
  responses: the co-learned opponent, every analytic strategy, trained best responses);
- the actor-critic and FQL guard tables judged on the test and arena starts against ``ne``
  and ``ne-r``, beside ``optimal`` and ``optimal-r`` from the same starts
  (:mod:`learning.experiments.judge.guards`);
- the regret to the best analytic invader per start on the league's ``arena`` and
  ``contested`` starts (vs ``optimal`` and ``optimal-r``; to NE alone beside it), for both
  invader learners trained on the paper's region (the tables of the earlier stages) and on
  the whole arena, for the ``anywhere`` and ``anywhere-prior`` actor-critics (aimed inputs, a
  zero actor or one that starts as ``ne-r``, each its own schedule and budget; their CPU
  seconds a policy and run 00's regret map beside them, the prior's untrained tables judged
  too) and for the straight invader;
- the co-learned pairs' exploitability over training against the analytic responses (the
  co-learning curve), and each learned guard's payoff map beside ``optimal-r``'s.

:func:`beyond_rows` turns the result into the report's headline rows.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from learning.experiments.judge.guards import judge_guards
from learning.experiments.judge.regret import REGRET_GUARDS, plot_regret_map, runs_regret
from learning.experiments.runs.guard import train_guards
from learning.presets import guard_preset, preset
from learning.qtable import load_qtable
from learning.train.guard import fixed_payoff
from learning.train.run import run_training
from sim.core.starts import REGIONS
from sim.util.stats import compact_interval as _ci
from sim.util.stats import mean_interval

_GUARD_STREAM = 4
"""Spawn-key entry of the guard tables' robot games (apart from the other stages' draws)."""
GUARD_RUNS = (
    ("improved", "ne"),
    ("paper", "ne"),
    ("improved", "straight"),
    ("anywhere-prior", "ne"),
)
"""The learned guards of the stage: (guard preset, the invader it trains against)."""
CURVE_POINTS = 4
"""Epochs (besides the start) the co-learned pairs are judged at for the co-learning curve."""


def run_beyond(
    out: Path,
    runs: int,
    epochs: int,
    eval_games: int,
    br_seeds: int,
    regret_starts: int | None,
    seed: int,
    paper_tables: dict[str, list[str]],
    workers: int,
    say: Callable[[str], None],
    anywhere_epochs: int | None = None,
    map_cells: int = 20,
    anywhere_runs: int = 5,
) -> dict[str, Any]:
    """Every figure of the stage (see the module's docstring), its runs written under ``out``.

    ``anywhere_epochs`` trains the ``anywhere`` invaders and guards for that many epochs
    (default: the presets' own budgets); ``anywhere_runs``: runs of the ``anywhere`` guard;
    ``map_cells``: cells a side of the regret and payoff maps.

    ``paper_tables`` names the invader tables already trained on the paper's region against
    the optimal guard (``{"paper": [...], "improved": [...]}``, file paths), whose regret is
    measured beside the arena-trained ones'.
    """
    from learning.experiments.judge.evaluate import evaluate_table
    from sim.physics import PhysicsParams

    t = time.perf_counter()
    result: dict[str, Any] = {
        "radius_aware": {
            "ne_r_vs_optimal_r": fixed_payoff("ne-r", "optimal-r"),
            "ne_vs_optimal_r": fixed_payoff("ne", "optimal-r"),
            "ne_r_vs_optimal": fixed_payoff("ne-r", "optimal"),
            "ne_vs_optimal": fixed_payoff("ne", "optimal"),
        }
    }
    robots = evaluate_table("ne-r", "optimal-r", "physics", eval_games, seed, workers=workers)
    result["radius_aware"]["robots"] = robots.summary()
    guards: dict[str, Any] = {}
    for name, invader in GUARD_RUNS:
        config = guard_preset(name, invader=invader, runs=runs, epochs=epochs, seed=seed)
        key = f"{name}-{invader}"
        guards[key] = train_guards(
            config, out / f"guard-{key}", workers, force=True, map_cells=map_cells
        )
        s = guards[key]
        say(
            f"      learned guard {key}: {s['mean']:.3f} +- {s['interval']['half_width'] or 0:.3f}"
            f" (optimal guard {s['optimal_payoff']:.3f}), {time.perf_counter() - t:.1f} s"
        )
    # The guard made for anywhere: its own budget (its epochs, fewer runs: each is a minute
    # of CPU), the CPU time a policy.
    budget = {} if anywhere_epochs is None else {"epochs": anywhere_epochs}
    config = guard_preset("anywhere", invader="ne", runs=anywhere_runs, seed=seed, **budget)
    cpu = time.process_time()
    guards["anywhere-ne"] = train_guards(
        config, out / "guard-anywhere-ne", workers, force=True, map_cells=map_cells
    )
    guards["anywhere-ne"]["cpu_s_per_policy"] = _cpu_per_policy(
        "anywhere guards", anywhere_runs, config.epochs, cpu, t, say
    )
    result["guards"] = guards
    result["guard_robots"] = _guard_on_robots(
        guards["improved-ne"]["files"]["guard_tables"], eval_games, seed, workers, PhysicsParams()
    )
    both = guard_preset("improved", learn="both", runs=runs, epochs=epochs, seed=seed)
    result["both"] = train_guards(
        both, out / "guard-both", workers, force=True, br_seeds=br_seeds, games=regret_starts,
        curve_points=CURVE_POINTS, map_cells=map_cells,
    )  # fmt: skip
    say(f"      both sides learning: co-learned {result['both']['mean']:.3f}, {_took(t)}")
    result["guards_judged"] = {
        key: judge_guards(
            [load_qtable(p, role="guard") for p in guards[key]["files"]["guard_tables"]],
            workers=workers,
            games=regret_starts,
        )
        for key in ("improved-ne", "paper-ne", "anywhere-prior-ne", "anywhere-ne")
    }
    say(f"      learned guards judged on the test and arena starts, {_took(t)}")
    regrets: dict[str, Any] = {}
    for name in ("paper", "improved"):
        for region in ("paper", "arena"):
            if region == "paper":
                tables = [load_qtable(p) for p in paper_tables[name]]
            else:
                config = preset(
                    name, guard="optimal", region=REGIONS["arena"], runs=runs, epochs=epochs,
                    seed=seed,
                )  # fmt: skip
                trained = run_training(config, workers=workers)
                tables = [config.table(s) for s in trained.simulations]
            regrets[f"{name}-{region}"] = runs_regret(tables, workers=workers, games=regret_starts)
    # The learners made for anywhere: their own schedules and budgets, the CPU time a policy;
    # the prior's starting tables judged beside it.
    result["anywhere"] = {}
    for name in ("anywhere", "anywhere-prior"):
        config = preset(name, guard="optimal", runs=runs, seed=seed, **budget)
        cpu = time.process_time()
        trained = run_training(config, workers=workers)
        result["anywhere"][name] = {
            "epochs": config.epochs,
            "cpu_s_per_policy": _cpu_per_policy(
                f"{name} invaders", runs, config.epochs, cpu, t, say
            ),
        }
        tables = [config.table(s) for s in trained.simulations]
        regrets[f"{name}-arena"] = runs_regret(tables, workers=workers, games=regret_starts)
        title = f"actor-critic invader ({name}, run 00 of seed {seed}): regret vs optimal"
        path = out / f"regret_map-{name}.png"
        plot_regret_map(tables[0], "optimal", path, cells=map_cells, title=title)
    untrained = preset("anywhere-prior").starting_table({"untrained": True})
    regrets["anywhere-prior-untrained"] = runs_regret(
        [untrained], workers=workers, games=regret_starts
    )
    regrets["straight"] = runs_regret(["straight"], workers=workers, games=regret_starts)
    result["regret"] = {"starts": regret_starts, **regrets}
    result["wall_s"] = time.perf_counter() - t
    say(f"      regret on the arena and contested starts, {_took(t)}")
    return result


def _guard_on_robots(
    paths: list[str], games: int, seed: int, workers: int, params
) -> dict[str, Any]:
    # Game k of table k's evaluations from its own stream of the reproduction's seed.
    tables = [load_qtable(p, role="guard") for p in paths]
    roots = [np.random.SeedSequence(seed, spawn_key=(_GUARD_STREAM, k)) for k in range(len(paths))]
    return guards_on_robots(tables, roots, games, workers, params)


def guards_on_robots(
    tables: list, roots: list[np.random.SeedSequence], games: int, workers: int, params
) -> dict[str, Any]:
    """Learned guard tables against the NE invader on the jittered model and on the robots.

    Table k plays ``games`` games on each from ``roots[k]`` (the same start jitter game for
    game), on the robots of ``params``; the optimal guard plays the same games from the same
    roots as the baseline. Returns the means over the tables with their intervals: model,
    robots, the gap robots minus model, the optimal guard's three, and how many tables beat
    the optimal guard on the robots.
    """
    from learning.experiments.judge.evaluate import evaluate_table
    from sim.registry import jittered_model

    def pair(guard: str, table, root: np.random.SeedSequence) -> tuple[float, float]:
        kw = {"guard_table": table} if table is not None else {}
        model = evaluate_table("ne", guard, "kinematic", games, root, world=jittered_model, **kw)
        robots = evaluate_table("ne", guard, "physics", games, root, params, workers=workers, **kw)
        return model.summary()["mean"], robots.summary()["mean"]

    learned = [pair("table", table, root) for table, root in zip(tables, roots, strict=True)]
    optimal = [pair("optimal", None, root) for root in roots]
    lm, lr = (np.array(v) for v in zip(*learned, strict=True))
    om, orr = (np.array(v) for v in zip(*optimal, strict=True))
    return {
        "games": games,
        "tables": len(tables),
        "model": mean_interval(lm),
        "robots": mean_interval(lr),
        "gap": mean_interval(lr - lm),
        "optimal_model": mean_interval(om),
        "optimal_robots": mean_interval(orr),
        "optimal_gap": mean_interval(orr - om),
        "above_optimal_on_robots": int(np.sum(lr > orr)),
    }


def _took(start: float) -> str:
    return f"{time.perf_counter() - start:.1f} s"


def _cpu_per_policy(
    what: str, runs: int, epochs: int, since: float, t: float, say: Callable[[str], None]
) -> float:
    """The CPU time [s] a policy took since process time ``since``, said with the stage's."""
    cpu = (time.process_time() - since) / runs
    say(f"      {what}: {runs} x {epochs} epochs, {cpu:.1f} CPU s a policy, {_took(t)}")
    return cpu


def beyond_rows(b: dict[str, Any]) -> list[tuple[str, str, str, str, str]]:
    """The headline rows of the stage: (result, paper, model, robots, robots touch rule)."""
    ra = b["radius_aware"]
    rob = ra["robots"]
    g = b["guards"]
    ac, fql, st = g["improved-ne"], g["paper-ne"], g["improved-straight"]
    gr = b["guard_robots"]
    both = b["both"]
    ex = both.get("exploitability")
    rg = b["regret"]

    def above(s: dict[str, Any]) -> str:
        return f"{s['runs_above_optimal']} / {s['runs']} above {s['optimal_payoff']:.3f}"

    def regret(key: str) -> str:
        # Contested starts, vs optimal / optimal-r: regret to the best analytic (to NE).
        r = rg[key]["contested"]
        return " / ".join(
            f"{r[g]['to_best_analytic']['mean']['mean']:.3f} "
            f"(NE {r[g]['to_benchmark']['mean']['mean']:.3f})"
            for g in REGRET_GUARDS
        )

    def p90(key: str) -> str:
        r = rg[key]["contested"]
        return " / ".join(f"{r[g]['to_best_analytic']['p90']['mean']:.3f}" for g in REGRET_GUARDS)

    aw, ap = b["anywhere"]["anywhere"], b["anywhere"]["anywhere-prior"]
    lc = both.get("co_learning_curve")
    curve = "-"
    if lc is not None:
        curve = "; ".join(
            f"{name}: "
            + ", ".join(
                f"{e}: {v:.3f}"
                for e, v in zip(lc["epochs"], lc[name]["nash_conv"]["mean"], strict=True)
            )
            for name in ("test", "arena")
            if name in lc
        )

    def judged(key: str) -> str:
        # The guard tables on test and arena vs ne and ne-r, optimal and optimal-r beside.
        j = b["guards_judged"][key]

        def cell(name: str, inv: str, first: bool) -> str:
            c = j[name][inv]
            names = ("optimal ", "optimal-r ") if first else ("", "")
            return (
                f"vs {inv} {c['learned']['mean']:.3f} ({names[0]}{c['optimal']:.3f}, "
                f"{names[1]}{c['optimal-r']:.3f})"
            )

        n = len(j["arena"]["ne"]["per_table"])
        above = ", ".join(
            f"{j['arena'][i]['above']['best_analytic']} / {n}" for i in ("ne", "ne-r")
        )
        return (
            f"test: {cell('test', 'ne', True)}, {cell('test', 'ne-r', False)}; arena: "
            f"{cell('arena', 'ne', False)}, {cell('arena', 'ne-r', False)}; above the best "
            f"analytic guard on arena: {above}"
        )

    captured = sum(o == "captured" for o in both["final_outcomes"])
    explo = "-"
    if ex is not None:
        explo = "; ".join(
            f"exploitability on {name}: guard {_ci(ex[name]['guard'])}, "
            f"invader {_ci(ex[name]['invader'])}, NashConv {_ci(ex[name]['nash_conv'])}"
            for name in ("test", "arena")
            if name in ex
        )
    return [
        (
            "radius-aware pair (M*): ne-r vs optimal-r; NE vs optimal-r; ne-r vs optimal",
            "(not in the paper)",
            f"{ra['ne_r_vs_optimal_r']:.3f}; {ra['ne_vs_optimal_r']:.3f}; "
            f"{ra['ne_r_vs_optimal']:.3f}",
            f"ne-r vs optimal-r: {rob['mean']:.3f} +- {rob['std']:.3f} sd",
            "-",
        ),
        (
            f"actor-critic guard (improved) vs NE invader, {ac['runs']} trained tables: its "
            "test start; judged on test and arena vs ne and ne-r",
            "(not in the paper)",
            f"{_ci(ac['interval'])}; {above(ac)}; {judged('improved-ne')}",
            f"{_ci(gr['robots'])}; gap {_ci(gr['gap'])} "
            f"(optimal guard {gr['optimal_gap']['mean']:+.2f})",
            "-",
        ),
        (
            "FQL guard (paper) vs NE invader; actor-critic guard vs straight invader",
            "-",
            f"{_ci(fql['interval'])}; {_ci(st['interval'])} (optimal {st['optimal_payoff']:.3f})",
            "-",
            "-",
        ),
        (
            "both sides learning (actor-critics): co-learned payoff; exploitability per side",
            "-",
            f"{_ci(both['interval'])}, {captured} / {len(both['final_outcomes'])} captured; "
            f"{explo}",
            "-",
            "-",
        ),
        (
            f"regret on {rg['paper-paper']['contested']['n_starts']} contested starts vs "
            "optimal / optimal-r (to NE): FQL paper region; arena",
            "-",
            f"{regret('paper-paper')}; {regret('paper-arena')}",
            "-",
            "-",
        ),
        (
            f"regret on {rg['paper-paper']['contested']['n_starts']} contested starts vs "
            "optimal / optimal-r (to NE): actor-critic paper region; arena; straight",
            "-",
            f"{regret('improved-paper')}; {regret('improved-arena')}; {regret('straight')}",
            "-",
            "-",
        ),
        (
            f"learners from anywhere: regret on {rg['paper-paper']['contested']['n_starts']} "
            "contested starts vs optimal / optimal-r (to NE), p90: actor-critic anywhere "
            f"(aimed inputs, zero actor, {aw['epochs']:,} epochs)",
            "(target <= 0.05, p90 <= 0.15)",
            f"{regret('anywhere-arena')}; p90 {p90('anywhere-arena')}",
            "-",
            "-",
        ),
        (
            f"learners from anywhere: regret on {rg['paper-paper']['contested']['n_starts']} "
            "contested starts vs optimal / optimal-r (to NE), p90: actor-critic anywhere-prior "
            f"(aimed inputs, actor starting as ne-r, {ap['epochs']:,} epochs); its untrained prior",
            "(target: mean < 0)",
            f"{regret('anywhere-prior-arena')}; p90 {p90('anywhere-prior-arena')}; prior: "
            f"{regret('anywhere-prior-untrained')}",
            "-",
            "-",
        ),
        (
            "actor-critic guard (anywhere-prior: radius-aware frame, prior optimal-r) vs NE "
            f"invader, {g['anywhere-prior-ne']['runs']} tables from the arena: judged on test "
            "and arena",
            "(target: above optimal-r)",
            judged("anywhere-prior-ne"),
            "-",
            "-",
        ),
        (
            f"actor-critic guard (anywhere: global headings from a zero actor, aimed inputs, "
            f"{g['anywhere-ne']['epochs']:,} epochs) vs NE invader, {g['anywhere-ne']['runs']} "
            "tables from the arena: judged on test and arena",
            "(target: arena vs ne >= optimal-r, vs ne-r within 0.05)",
            judged("anywhere-ne"),
            "-",
            "-",
        ),
        (
            "both sides learning: NashConv over training, against the co-learned opponent and "
            "the analytic responses (epoch: mean)",
            "-",
            curve,
            "-",
            "-",
        ),
    ]
