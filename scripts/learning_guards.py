"""Learning guards, starts anywhere, both sides learning: the figures and their targets.

Three parts, every run trained on the held-out evaluation seeds 100-109 (one run per seed):

1. learned guards (FQL with the paper's schedule, the actor-critic with its own ``improved``
   schedule) against the NE and the straight invader, beside the optimal guard's payoff
   against the same invader (the baseline, played here; the guard maximises);
2. the regret to the NE invader from 200 arena starts no training drew (vs the optimal
   guard) of the actor-critic and the paper's FQL invader, each trained on the paper's region
   and on the whole arena (and the ``improved-arena`` preset, the actor-critic's schedule for
   the whole arena); the straight invader is the simple baseline;
3. both sides learning (each learner): the co-learned payoff and how many co-learned test
   games ended in a capture, each frozen side against its analytic opponent, and each side's
   exploitability from the test start (every analytic strategy and 3 trained best
   responses per run);
4. the learned guard on the robots: each actor-critic guard table of part 1 (vs the NE
   invader) played greedily on the physics robots and on the model with the robots' start
   jitter (the same draws, game for game), the gap robots - model per table, beside the
   optimal guard on the same two setups (the guard's sim-to-real gap).

    python scripts/learning_guards.py            # the full figures (minutes)
    python scripts/learning_guards.py --quick    # a smoke run: 2 seeds, short runs
    python scripts/learning_guards.py --parts 4  # only the guard on the robots
"""

from __future__ import annotations

import argparse
import time
from typing import Any

import numpy as np

from learning.cli.common import script_parser
from learning.experiments.guard_run import prior, summarise
from learning.experiments.regret import regret_from_arena
from learning.experiments.stats import format_interval, mean_interval
from learning.guard_training import fixed_payoff, run_guard_simulations
from learning.presets import EVALUATION_SEEDS, guard_preset, preset
from learning.training import run_training
from sim.starts import REGIONS

TARGETS = {
    "guard_mean": 4.10,
    "guard_runs_above": 8,
    "regret_mean": 0.05,
    "regret_p90": 0.15,
}
"""The targets the figures are reported against (met or not)."""


def _guard_runs(
    name: str, invader: str, seeds, epochs: int | None, workers: int, frame: str = "relative"
):
    finals = []
    for seed in seeds:
        over: dict[str, Any] = {"invader": invader, "runs": 1, "seed": seed, "frame": frame}
        if epochs is not None:
            over["epochs"] = epochs
        config = guard_preset(name, **over)
        finals += [s.test_payoffs[-1] for s in run_guard_simulations(config, workers)]
    return config, np.array(finals)


def learned_guards(seeds, epochs, workers) -> list[dict[str, Any]]:
    """Part 1: one row per (learner, invader)."""
    rows = []
    cells = [(n, i, "relative") for n in ("paper", "improved") for i in ("ne", "straight")]
    for name, invader, frame in [*cells, ("improved", "ne", "global")]:
        config, finals = _guard_runs(name, invader, seeds, epochs, workers, frame)
        baseline = fixed_payoff(invader, "optimal")
        stat = mean_interval(finals)
        rows.append(
            {
                "learner": config.label,
                "preset": name,
                "invader": invader,
                "finals": finals,
                "stat": stat,
                "optimal": baseline,
                "irrational": fixed_payoff(invader, "irrational"),
                "above": int(np.sum(finals > baseline)),
                "prior": prior(config.learner, frame),
                "frame": frame,
            }
        )
    return rows


def regrets(seeds, epochs, games: int, workers: int) -> list[dict[str, Any]]:
    """Part 2: one row per (learner, training region); regrets from ``games`` arena starts."""
    start_seed = EVALUATION_SEEDS[0]
    rows = []
    cells = [(n, r) for n in ("paper", "improved") for r in ("paper", "arena")]
    for name, region in [*cells, ("improved-arena", "arena")]:
        per_run = []
        for seed in seeds:
            over: dict[str, Any] = {"guard": "optimal", "runs": 1, "seed": seed}
            if region != "paper" and name != "improved-arena":
                over["region"] = REGIONS[region]
            if epochs is not None:
                over["epochs"] = epochs
            config = preset(name, **over)
            result = run_training(config, workers=workers)
            table = config.table(result.simulations[0])
            per_run.append(regret_from_arena(table, "optimal", games, start_seed)["regret"])
        rows.append(
            {
                "learner": config.label,
                "preset": name,
                "region": region,
                "mean": mean_interval([r["mean"] for r in per_run]),
                "median": mean_interval([r["median"] for r in per_run]),
                "p90": mean_interval([r["p90"] for r in per_run]),
                "max": mean_interval([r["max"] for r in per_run]),
            }
        )
    straight = regret_from_arena("straight", "optimal", games, start_seed)["regret"]
    rows.append({"learner": "straight invader (baseline)", "region": "-", "single": straight})
    return rows


def both_learning(seeds, epochs, br_seeds, workers) -> list[dict[str, Any]]:
    """Part 3: one row per learner; the runs of all seeds pooled."""
    rows = []
    for name in ("paper", "improved"):
        sims, config = [], None
        for seed in seeds:
            over: dict[str, Any] = {"learn": "both", "runs": 1, "seed": seed}
            if epochs is not None:
                over["epochs"] = epochs
            config = guard_preset(name, **over)
            sims.append(
                summarise(
                    config, run_guard_simulations(config, workers), br_seeds, workers, ("test",)
                )
            )
        assert config is not None
        rows.append(
            {
                "learner": config.label,
                "co": mean_interval([s["final_payoffs"][0] for s in sims]),
                "guard_vs_ne": mean_interval(
                    [s["frozen_vs_analytic"]["guard_vs_ne_invader"]["mean"] for s in sims]
                ),
                "invader_vs_opt": mean_interval(
                    [s["frozen_vs_analytic"]["invader_vs_optimal_guard"]["mean"] for s in sims]
                ),
                "captured": sum(o == "captured" for s in sims for o in s["final_outcomes"]),
                "games": sum(len(s["final_outcomes"]) for s in sims),
                "exploit_guard": mean_interval([_gain(s, "guard") for s in sims]),
                "exploit_invader": mean_interval([_gain(s, "invader") for s in sims]),
            }
        )
    return rows


def guards_on_robots(seeds, epochs, games: int, workers: int) -> dict[str, Any]:
    """Part 4: the actor-critic guard of each seed (vs NE) on the robots and on the model.

    Each table's ``games`` games on the model (with the robots' start jitter) and on the
    robots draw from the same seed (``SeedSequence((seed, 4))``), so game k starts from the
    same jittered poses on both; the optimal guard plays the same games as the baseline.
    """
    from learning.experiments.beyond_paper import guards_on_robots as on_robots
    from sim.physics import PhysicsParams

    tables = []
    for seed in seeds:
        over: dict[str, Any] = {"invader": "ne", "runs": 1, "seed": seed}
        if epochs is not None:
            over["epochs"] = epochs
        config = guard_preset("improved", **over)
        (sim,) = run_guard_simulations(config, workers)
        tables.append(config.guard_table(sim.guard, {"seed": seed}))
    roots = [np.random.SeedSequence((seed, 4)) for seed in seeds]
    return {"learner": config.label, **on_robots(tables, roots, games, workers, PhysicsParams())}


def _gain(summary: dict[str, Any], side: str) -> float:
    # One run a seed: its exploitability from the test start (every analytic response and
    # the trained ones, never below 0).
    return summary["exploitability"]["test"][side]["per_run"][0]


def _met(ok: bool) -> str:
    return "met" if ok else "NOT met"


def report(args: argparse.Namespace) -> None:
    seeds = EVALUATION_SEEDS[:2] if args.quick else EVALUATION_SEEDS
    epochs = 30 if args.quick else None
    games = 20 if args.quick else args.games
    br = 1 if args.quick else 3
    start = time.perf_counter()
    print(f"held-out seeds {seeds[0]}-{seeds[-1]}, one run each; epochs: {epochs or 'presets'}")
    parts = {int(p) for p in args.parts.split(",")}
    print("\n1. learned guards vs fixed invaders (final test payoff, the guard maximises)")
    for r in learned_guards(seeds, epochs, args.workers) if 1 in parts else []:
        s = r["stat"]
        print(
            f"  {r['learner']:<12} vs {r['invader']:<8} ({r['frame']}): {format_interval(s, 3)}"
            f"  [{s['ci_low']:.3f}, {s['ci_high']:.3f}]  runs above optimal {r['above']}/"
            f"{len(r['finals'])}; optimal guard {r['optimal']:.3f} (ratio "
            f"{s['mean'] / r['optimal']:.3f}), irrational {r['irrational']:.3f}"
        )
        print(f"  {'':<12}    prior: {r['prior']}")
        if r["preset"] == "improved" and r["invader"] == "ne" and r["frame"] == "relative":
            ok = (
                s["mean"] >= TARGETS["guard_mean"]
                and s["ci_low"] > r["optimal"]
                and r["above"] >= TARGETS["guard_runs_above"]
            )
            print(
                f"  target (mean >= 4.10, interval above {r['optimal']:.3f}, >= 8 of 10 runs "
                f"above): {_met(ok)}"
            )
    print(f"\n2. regret to the NE invader from {games} held-out arena starts (vs optimal guard)")
    for r in regrets(seeds, epochs, games, args.workers) if 2 in parts else []:
        if "single" in r:
            x = r["single"]
            print(
                f"  {r['learner']}: mean {x['mean']:.3f}, median {x['median']:.3f}, "
                f"p90 {x['p90']:.3f}, max {x['max']:.3f}"
            )
            continue
        print(
            f"  {r['learner']:<12} ({r['preset']}) trained on {r['region']:<5}: "
            f"mean {format_interval(r['mean'], 3)}"
            f", median {r['median']['mean']:.3f}, p90 {format_interval(r['p90'], 3)}, "
            f"max {r['max']['mean']:.3f}"
        )
        if r["preset"].startswith("improved") and r["region"] == "arena":
            ok = r["mean"]["mean"] <= TARGETS["regret_mean"] and r["p90"]["mean"] <= 0.15
            print(f"  target (mean <= 0.05, p90 <= 0.15): {_met(ok)}")
    print(
        "\n3. both sides learning (co-learned test payoff; exploitability from the test start "
        "over the analytic and trained responses)"
    )
    for r in both_learning(seeds, epochs, br, args.workers) if 3 in parts else []:
        print(
            f"  {r['learner']:<12}: co-learned {format_interval(r['co'], 3)}; frozen guard vs "
            f"NE {format_interval(r['guard_vs_ne'], 3)}; frozen invader vs optimal "
            f"{format_interval(r['invader_vs_opt'], 3)}; {r['captured']} / {r['games']} "
            "co-learned test games captured"
        )
        print(
            f"  {'':<12}  exploitability: guard {format_interval(r['exploit_guard'], 3)}, "
            f"invader {format_interval(r['exploit_invader'], 3)} ({br} best responses per run)"
        )
    if 4 in parts:
        robot_games = 2 if args.quick else args.robot_games
        print(
            f"\n4. the actor-critic guard (vs NE) on the robots, {robot_games} games a table "
            "(model: the same start jitter)"
        )
        r = guards_on_robots(seeds, epochs, robot_games, args.workers)
        print(
            f"  {r['learner']:<12}: model {format_interval(r['model'], 3)}, robots "
            f"{format_interval(r['robots'], 3)}, gap robots - model {format_interval(r['gap'], 3)}"
            f" ({r['tables']} tables)"
        )
        print(
            f"  optimal guard : model {format_interval(r['optimal_model'], 3)}, robots "
            f"{format_interval(r['optimal_robots'], 3)}, gap {format_interval(r['optimal_gap'], 3)}"
            f"; learned above the optimal guard on the robots: {r['above_optimal_on_robots']} / "
            f"{r['tables']} seeds"
        )
    print(f"\nwall {time.perf_counter() - start:.0f} s (2 shared cores; other jobs running)")


def build_parser() -> argparse.ArgumentParser:
    p = script_parser(__doc__)
    p.add_argument("--quick", action="store_true", help="2 seeds, 30 epochs, 20 starts")
    p.add_argument("--games", type=int, default=200, help="arena starts of the regret")
    p.add_argument("--workers", type=int, default=2, help="threads")
    p.add_argument("--parts", default="1,2,3,4", help="which parts to run, e.g. 2 or 1,3")
    p.add_argument(
        "--robot-games", type=int, default=5, help="part 4: games per table on each setup"
    )
    return p


def main(argv: list[str] | None = None) -> None:
    report(build_parser().parse_args(argv))


if __name__ == "__main__":
    main()
