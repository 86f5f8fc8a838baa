"""Learning guards, starts anywhere, both sides learning: judged from anywhere, in the league.

Every run is trained on the held-out evaluation seeds 100-109 (one run per seed), its tables
written under ``--out``; every figure is then judged as docs/rules.md §8 says: from the test
start and from the 200 arena starts (or the contested ones), against every analytic strategy.

1. learned guards (FQL with the paper's schedule, the actor-critic with its ``improved``
   schedule, trained against the NE or the straight invader from the paper's region, and the
   ``anywhere`` and ``anywhere-prior`` guards from the arena): each
   table against ``ne``, ``ne-r`` and ``straight`` on ``test`` and ``arena``, beside the
   analytic guards from the same starts, and how many tables beat the best analytic guard;
2. the regret to the best analytic invader per start on ``contested`` and ``arena`` (vs
   ``optimal`` and ``optimal-r``; to NE alone beside it) of the actor-critic and the paper's
   FQL invader, each trained on the paper's region and on the whole arena (and the
   ``improved-arena`` and ``anywhere`` presets); the straight invader is the simple baseline;
3. both sides learning (each guard preset: FQL, the actor-critic, ``anywhere`` from no
   prior and both priors in ``anywhere-prior``): the co-learned payoff, how many co-learned
   test games ended in a capture, and per run the exploitability of each side and NashConv
   on ``test`` and ``arena`` (responses: the co-learned opponent, every analytic strategy, 3
   trained best responses per run, side and set (``--best-responses``); which response
   achieved it);
4. the learned guard on the robots: each actor-critic guard table of part 1 (vs the NE
   invader) played greedily on the physics robots and on the model with the robots' start
   jitter (the same draws, game for game), beside the optimal guard on the same two setups;
5. the learners from anywhere on the robots: the ``anywhere`` and ``anywhere-prior`` invaders
   and the ``improved``, ``anywhere`` and ``anywhere-prior`` guards (three seeds each) in the
   league on the first 50 contested starts at which both robots' chassis fit inside the
   walls, on the model and on the robots, beside the analytic strategies: each one's
   sim-to-real gap.

``--markdown`` prints the tables docs/results.md holds (``scripts/dev/check_docs.py
--tables`` pastes them); the figures are the same on every run (no timing in them).

    python scripts/measure/learning_guards.py              # the full figures (about 15 minutes)
    python scripts/measure/learning_guards.py --quick      # a smoke run: 2 seeds, short runs
    python scripts/measure/learning_guards.py --parts 1,3  # a subset (part 5: --parts 5)
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path
from typing import Any

import numpy as np

from learning.cli.common import script_parser
from learning.experiments.judge.exploitability import pool_shares
from learning.experiments.judge.guards import judge_guards
from learning.experiments.judge.regret import REGRET_GUARDS, runs_regret
from learning.experiments.runs.guard import prior, summarise
from learning.presets import EVALUATION_SEEDS, guard_preset, preset
from learning.qtable import save_qtable
from learning.train.guard import run_guard_simulations
from learning.train.run import run_training
from sim.core.starts import REGIONS
from sim.util import atomic
from sim.util.stats import compact_interval, mean_interval

GUARD_ROWS = (
    ("paper", "ne", "relative"),
    ("improved", "ne", "relative"),
    ("improved", "straight", "relative"),
    ("improved", "ne", "global"),
    ("anywhere", "ne", "global"),
    ("anywhere-prior", "ne", "radius-aware"),
)
"""Part 1: (guard preset, invader trained against, heading frame)."""
REGRET_ROWS = (
    ("paper", "paper"),
    ("paper", "arena"),
    ("improved", "paper"),
    ("improved", "arena"),
    ("improved-arena", "arena"),
    ("anywhere", "arena"),
    ("anywhere-prior", "arena"),
    ("anywhere-prior", "untrained"),
)
"""Part 2: (invader preset, training region; ``untrained``: the preset's starting tables, its
prior, judged as they are)."""
BOTH_ROWS = ("paper", "improved", "anywhere", "anywhere-prior")
"""Part 3: the guard presets trained with both sides learning (each its invader's settings)."""


def _ci(stat: dict[str, Any]) -> str:
    return compact_interval(stat, 3)


def guard_table(name: str, seed: int, epochs, workers: int, path: Path | None, **over: Any):
    """One guard run of preset ``name`` on ``seed``: its table (kept at ``path``), final payoff."""
    if epochs is not None:
        over["epochs"] = epochs
    config = guard_preset(name, runs=1, seed=seed, **over)
    (sim,) = run_guard_simulations(config, workers)
    table = config.guard_table(sim.guard, {"config": config.to_dict(), "seed": seed})
    if path is not None:
        save_qtable(path, table)
    return config, table, float(sim.test_payoffs[-1])


def invader_table(name: str, seed: int, epochs, workers: int, path: Path, **over: Any):
    """One invader run of preset ``name`` against the optimal guard on ``seed``: its table."""
    if epochs is not None:
        over["epochs"] = epochs
    config = preset(name, guard="optimal", runs=1, seed=seed, **over)
    table = config.table(run_training(config, workers=workers).simulations[0])
    save_qtable(path, table)
    return config, table


def learned_guards(
    seeds, epochs, workers: int, out: Path, presets: set[str] | None = None
) -> list[dict[str, Any]]:
    """Part 1: one row per (preset, invader, frame), every table judged on test and arena."""
    rows = []
    for name, invader, frame in GUARD_ROWS:
        if presets is not None and name not in presets:
            continue
        tables, finals = [], []
        for seed in seeds:
            path = out / "guards" / f"{name}-{invader}-{frame}-seed{seed}.npz"
            config, table, final = guard_table(
                name, seed, epochs, workers, path, invader=invader, frame=frame
            )
            tables.append(table)
            finals.append(final)
        rows.append(
            {
                "learner": config.label,
                "preset": name,
                "invader": invader,
                "frame": frame,
                "prior": prior(config.learner, frame),
                "trained_start": mean_interval(finals),
                "judged": judge_guards(tables, workers=workers),
            }
        )
    return rows


def regrets(
    seeds, epochs, workers: int, out: Path, presets: set[str] | None = None
) -> list[dict[str, Any]]:
    """Part 2: one row per (preset, training region), its tables' regret over the runs."""
    rows = []
    for name, region in REGRET_ROWS:
        if presets is not None and name not in presets:
            continue
        tables = []
        if region == "untrained":
            config = preset(name)
            rows.append(
                {
                    "learner": config.label,
                    "preset": name,
                    "region": region,
                    "regret": runs_regret([config.starting_table()], workers=workers),
                }
            )
            continue
        for seed in seeds:
            over: dict[str, Any] = {}
            if preset(name).region != REGIONS[region]:  # not the preset's own region
                over["region"] = REGIONS[region]
            path = out / "invaders" / f"{name}-{region}-seed{seed}.npz"
            config, table = invader_table(name, seed, epochs, workers, path, **over)
            tables.append(table)
        rows.append(
            {
                "learner": config.label,
                "preset": name,
                "region": region,
                "regret": runs_regret(tables, workers=workers),
            }
        )
    rows.append(
        {
            "learner": "straight invader (baseline)",
            "preset": "-",
            "region": "-",
            "regret": runs_regret(["straight"], workers=workers),
        }
    )
    return rows


def both_learning(
    seeds, epochs, br_seeds: int, workers: int, out: Path, presets: set[str] | None = None
) -> list[dict[str, Any]]:
    """Part 3: one row per guard preset, one co-learning run per seed, judged on test and arena."""
    rows = []
    for name in BOTH_ROWS:
        if presets is not None and name not in presets:
            continue
        summaries, config = [], None
        for seed in seeds:
            over: dict[str, Any] = {"learn": "both", "runs": 1, "seed": seed}
            if epochs is not None:
                over["epochs"] = epochs
            config = guard_preset(name, **over)
            sims = run_guard_simulations(config, workers)
            for s in sims:
                meta = {"config": config.to_dict(), "seed": seed}
                save_qtable(
                    out / "both" / f"{name}-seed{seed}-invader.npz",
                    config.invader_table(s.invader, meta),
                )
                save_qtable(
                    out / "both" / f"{name}-seed{seed}-guard.npz", config.guard_table(s.guard, meta)
                )
            summaries.append(summarise(config, sims, br_seeds, workers, ("test", "arena")))
        assert config is not None
        judged: dict[str, Any] = {}
        for set_name in ("test", "arena"):
            judged[set_name] = {}
            for side in ("guard", "invader", "nash_conv"):
                values = [s["exploitability"][set_name][side]["per_run"][0] for s in summaries]
                judged[set_name][side] = {**mean_interval(values), "per_run": values}
            for side in ("guard", "invader"):
                by = [s["exploitability"][set_name][side]["by"] for s in summaries]
                judged[set_name][side]["by"] = pool_shares(by)
        rows.append(
            {
                "learner": config.label,
                "preset": name,
                "co": mean_interval([s["final_payoffs"][0] for s in summaries]),
                "guard_vs_ne": mean_interval(
                    [s["frozen_vs_analytic"]["guard_vs_ne_invader"]["mean"] for s in summaries]
                ),
                "invader_vs_optimal": mean_interval(
                    [s["frozen_vs_analytic"]["invader_vs_optimal_guard"]["mean"] for s in summaries]
                ),
                "captured": sum(o == "captured" for s in summaries for o in s["final_outcomes"]),
                "games": sum(len(s["final_outcomes"]) for s in summaries),
                "exploitability": judged,
                "best_responses_per_run": br_seeds,
            }
        )
    return rows


def guards_on_robots(seeds, epochs, games: int, workers: int) -> dict[str, Any]:
    """Part 4: the actor-critic guard of each seed (vs NE) on the robots and on the model.

    Each table's ``games`` games on the model (with the robots' start jitter) and on the
    robots draw from the same seed (``SeedSequence((seed, 4))``), so game k starts from the
    same jittered poses on both; the optimal guard plays the same games as the baseline.
    """
    from learning.experiments.paper.beyond import guards_on_robots as on_robots
    from sim.physics import PhysicsParams

    tables, config = [], None
    for seed in seeds:
        config, table, _ = guard_table("improved", seed, epochs, workers, None, invader="ne")
        tables.append(table)
    roots = [np.random.SeedSequence((seed, 4)) for seed in seeds]
    assert config is not None
    return {"learner": config.label, **on_robots(tables, roots, games, workers, PhysicsParams())}


ROBOT_INVADERS = ("anywhere", "anywhere-prior")
"""Part 5: the invader presets trained from anywhere that play on the robots."""
ROBOT_GUARDS = ("improved", "anywhere", "anywhere-prior")
"""Part 5: the guard presets (vs NE) that play on the robots."""


def learners_on_robots(seeds, epochs, starts: int, workers: int, out: Path) -> dict[str, Any]:
    """Part 5: the learners from anywhere on the robots, in the league, beside the analytic ones.

    One table per seed and preset; the invaders against the analytic guards and the guards
    against the analytic invaders, from the first ``starts`` contested starts, on the model and
    on the robots (start ``k`` with seed ``k``: the same jitter for every pair). Per entrant and
    opponent: the mean payoff on each, and the gap robots minus model (per start, averaged over
    the entrant's tables; its 95 % interval over the starts).
    """
    from learning.experiments.judge.league import (
        Entrant,
        analytic,
        play_league,
        robot_starts,
        start_set,
    )
    from sim.physics import PhysicsParams

    # The robots play the contested starts at which every chassis fits inside the walls.
    contested = start_set("contested")
    fitting = robot_starts(contested)
    chosen = fitting[:starts]
    inv_tables: dict[str, list] = {}
    for name in ROBOT_INVADERS:
        inv_tables[name] = []
        for seed in seeds:
            path = out / "robots" / f"invader-{name}-seed{seed}.npz"
            inv_tables[name].append(invader_table(name, seed, epochs, workers, path)[1])
    grd_tables: dict[str, list] = {}
    for name in ROBOT_GUARDS:
        grd_tables[name] = []
        for seed in seeds:
            path = out / "robots" / f"guard-{name}-seed{seed}.npz"
            grd_tables[name].append(guard_table(name, seed, epochs, workers, path, invader="ne")[1])
    invaders = analytic("invader") + [
        Entrant(f"{n}-{k}", "invader", None, t) for n, ts in inv_tables.items()
        for k, t in enumerate(ts)
    ]  # fmt: skip
    guards = analytic("guard") + [
        Entrant(f"{n}-{k}", "guard", None, t) for n, ts in grd_tables.items()
        for k, t in enumerate(ts)
    ]  # fmt: skip
    result: dict[str, Any] = {
        "starts": len(chosen),
        "contested_fitting": len(fitting),
        "contested": len(contested),
        "tables_per_preset": len(seeds),
    }
    for side, mine, theirs in (
        ("invader", invaders, analytic("guard")),
        ("guard", guards, analytic("invader")),
    ):
        ours = (mine, theirs) if side == "invader" else (theirs, mine)
        model = play_league(*ours, chosen, "contested", workers=workers)
        robots = play_league(
            *ours, chosen, "contested", backend="physics", params=PhysicsParams(),
            workers=workers, units=out / "robots" / "units",
        )  # fmt: skip
        groups = {e.label: [k] for k, e in enumerate(mine) if e.analytic}
        for k, e in enumerate(mine):
            if not e.analytic:
                groups.setdefault(e.label.rsplit("-", 1)[0], []).append(k)
        rows = []
        for who, rows_of in groups.items():
            for o, opp in enumerate(theirs):
                if opp.label == "irrational" or (side == "guard" and opp.label == "straight"):
                    continue
                take = (
                    (lambda a, r=rows_of, o=o: a[r][:, o])
                    if side == "invader"
                    else (lambda a, r=rows_of, o=o: a[o][r])
                )
                m, r = take(model.payoffs), take(robots.payoffs)  # [tables, starts]
                gap = (r - m).mean(axis=0)
                rows.append(
                    {
                        "who": who,
                        "against": opp.label,
                        "tables": len(rows_of),
                        "model": float(m.mean()),
                        "robots": float(r.mean()),
                        "gap": mean_interval(gap),
                    }
                )
        result[side] = rows
    return result


def robots_table_md(r: dict[str, Any]) -> str:
    """Part 5 as Markdown: model, robots and gap per entrant and opponent."""
    head = (
        f"| entrant (tables) | against | model ({r['starts']} contested starts the robots fit) | "
        "robots | "
        "gap robots - model (95 % over starts) |\n| --- | --- | --- | --- | --- |\n"
    )
    lines = [
        f"| {row['who']} ({row['tables']}) | {row['against']} | {row['model']:.3f} | "
        f"{row['robots']:.3f} | {_ci(row['gap'])} |"
        for side in ("invader", "guard")
        for row in r[side]
    ]
    return head + "\n".join(lines)


# -- the tables ---------------------------------------------------------------------------------


def guard_table_md(rows: list[dict[str, Any]]) -> str:
    """Part 1 as Markdown: each guard vs ne and ne-r on test and arena, analytic guards first."""
    head = (
        "| guard (trained vs) | test: vs ne | test: vs ne-r | arena: vs ne | arena: vs ne-r | "
        "tables above the best analytic guard (arena: ne, ne-r) |\n| --- | --- | --- | --- | "
        "--- | --- |\n"
    )
    j0 = rows[0]["judged"]
    lines = []
    for g in ("optimal", "optimal-r", "irrational"):
        cells = [f"{j0[s][i][g]:.3f}" for s in ("test", "arena") for i in ("ne", "ne-r")]
        lines.append(f"| {g} guard (analytic) | " + " | ".join(cells) + " | - |")
    for r in rows:
        j = r["judged"]
        cells = [_ci(j[s][i]["learned"]) for s in ("test", "arena") for i in ("ne", "ne-r")]
        n = len(j["arena"]["ne"]["per_table"])
        above = ", ".join(
            f"{j['arena'][i]['above']['best_analytic']} / {n}" for i in ("ne", "ne-r")
        )
        frame = "" if r["frame"] == "relative" else f", `--frame {r['frame']}`"
        what = f"{r['learner']} guard, `{r['preset']}`{frame} ({r['invader']})"
        lines.append(f"| {what} | " + " | ".join(cells) + f" | {above} |")
    return head + "\n".join(lines)


def regret_table_md(rows: list[dict[str, Any]]) -> str:
    """Part 2 as Markdown: the regret on contested and arena vs optimal and optimal-r."""
    n_c = rows[0]["regret"]["contested"]["n_starts"]
    head = (
        f"| invader (preset, training region) | contested ({n_c}) vs optimal: regret, p90, "
        "beats every analytic | vs optimal-r | arena (200) vs optimal | vs optimal-r |\n"
        "| --- | --- | --- | --- | --- |\n"
    )
    lines = []
    for r in rows:
        cells = []
        for s in ("contested", "arena"):
            for g in REGRET_GUARDS:
                b, n = r["regret"][s][g]["to_best_analytic"], r["regret"][s][g]["to_benchmark"]
                text = f"{_ci(b['mean'])} (NE {n['mean']['mean']:.3f})"
                if s == "contested":
                    beats = 100 * b["beats_every_analytic"]["mean"]
                    text += f"; p90 {b['p90']['mean']:.3f}; {beats:.1f} %"
                cells.append(text)
        where = "-" if r["region"] == "-" else f"`{r['preset']}`, {r['region']}"
        lines.append(f"| {r['learner']} ({where}) | " + " | ".join(cells) + " |")
    return head + "\n".join(lines)


def both_table_md(rows: list[dict[str, Any]]) -> str:
    """Part 3 as Markdown: co-learned payoff, captures, exploitability per side and NashConv."""
    head = (
        "| learner | co-learned payoff | captured | test: exploitability of the guard | "
        "of the invader | NashConv | arena: of the guard | of the invader | NashConv |\n"
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- |\n"
    )
    lines = []
    for r in rows:
        cells = []
        for s in ("test", "arena"):
            e = r["exploitability"][s]
            for side in ("guard", "invader"):
                top = next(iter(e[side]["by"].items()))
                cells.append(f"{_ci(e[side])}; by {top[0]} {100 * top[1]:.0f} %")
            cells.append(_ci(e["nash_conv"]))
        lines.append(
            f"| {r['learner']} (`{r.get('preset', '-')}`) | {_ci(r['co'])} | "
            f"{r['captured']} / {r['games']} | " + " | ".join(cells) + " |"
        )
    return head + "\n".join(lines)


def report(args: argparse.Namespace) -> dict[str, Any]:
    seeds = EVALUATION_SEEDS[:2] if args.quick else EVALUATION_SEEDS[: args.runs]
    epochs = 30 if args.quick else None
    br = 1 if args.quick else args.best_responses
    out = Path(args.out)
    start = time.perf_counter()
    parts = {int(p) for p in args.parts.split(",")}
    presets = None if args.presets is None else set(args.presets.split(","))
    results: dict[str, Any] = {"seeds": list(seeds), "epochs": epochs, "best_responses": br}
    say = (lambda *_: None) if args.markdown else print
    say(f"held-out seeds {seeds[0]}-{seeds[-1]}, one run each; epochs: {epochs or 'presets'}")
    if 1 in parts:
        results["guards"] = learned_guards(seeds, epochs, args.workers, out, presets)
        say("\n1. learned guards judged on test and arena (mean payoff; the guard maximises)")
        say(guard_table_md(results["guards"]))
    if 2 in parts:
        results["regret"] = regrets(seeds, epochs, args.workers, out, presets)
        say("\n2. regret to the best analytic invader per start (to NE alone in brackets)")
        say(regret_table_md(results["regret"]))
    if 3 in parts:
        results["both"] = both_learning(seeds, epochs, br, args.workers, out, presets)
        say(f"\n3. both sides learning ({br} trained best responses per run, side and set)")
        say(both_table_md(results["both"]))
        for r in results["both"]:
            say(
                f"  {r['learner']}: frozen guard vs NE {_ci(r['guard_vs_ne'])}, frozen invader "
                f"vs optimal {_ci(r['invader_vs_optimal'])} (test start)"
            )
    if 4 in parts:
        robot_games = 2 if args.quick else args.robot_games
        r = guards_on_robots(seeds, epochs, robot_games, args.workers)
        results["robots"] = r
        say(
            f"\n4. the actor-critic guard (vs NE) on the robots, {robot_games} games a table "
            f"(model: the same start jitter)\n  {r['learner']:<12}: model {_ci(r['model'])}, "
            f"robots {_ci(r['robots'])}, gap robots - model {_ci(r['gap'])}\n  optimal guard : "
            f"model {_ci(r['optimal_model'])}, robots {_ci(r['optimal_robots'])}, gap "
            f"{_ci(r['optimal_gap'])}; learned above the optimal guard on the robots: "
            f"{r['above_optimal_on_robots']} / {r['tables']} seeds"
        )
    if 5 in parts:
        robot_seeds = seeds[:2] if args.quick else seeds[:3]
        starts = 4 if args.quick else args.robot_starts
        results["robots_league"] = learners_on_robots(
            robot_seeds, epochs, starts, args.workers, out
        )
        say(
            f"\n5. the learners from anywhere on the robots ({len(robot_seeds)} tables a preset, "
            f"the first {starts} contested starts; start k with seed k on both)"
        )
        say(robots_table_md(results["robots_league"]))
    atomic.write_json(out / "results.json", results)
    say(f"\nwrote {out}/ (the tables, results.json); wall {time.perf_counter() - start:.0f} s")
    if args.markdown:
        blocks = {1: ("guards", guard_table_md), 2: ("regret", regret_table_md)}
        blocks[3] = ("both", both_table_md)
        blocks[5] = ("robots_league", robots_table_md)
        print("\n\n".join(f(results[k]) for p, (k, f) in sorted(blocks.items()) if p in parts))
    return results


def build_parser() -> argparse.ArgumentParser:
    p = script_parser(__doc__)
    p.add_argument("--quick", action="store_true", help="2 seeds, 30 epochs, 1 best response")
    p.add_argument("--workers", type=int, default=2, help="threads")
    p.add_argument(
        "--runs",
        type=int,
        choices=range(2, len(EVALUATION_SEEDS) + 1),
        default=len(EVALUATION_SEEDS),
        metavar="N",
        help="one run on each of the first N held-out seeds, in [2, 10] (default: 10)",
    )
    p.add_argument(
        "--best-responses",
        type=int,
        choices=range(1, 6),
        default=3,
        metavar="K",
        help="part 3: trained best responses per run, side and set, in [1, 5] (default: 3)",
    )
    p.add_argument(
        "--parts", default="1,2,3,4", help="which parts to run, e.g. 2 or 1,3 (5: on request)"
    )
    p.add_argument(
        "--presets", help="parts 1-3: only the rows of these presets, e.g. anywhere-prior"
    )
    p.add_argument(
        "--robot-games", type=int, default=5, help="part 4: games per table on each setup"
    )
    p.add_argument(
        "--robot-starts", type=int, default=50, help="part 5: contested starts on the robots"
    )
    p.add_argument("--out", default="runs/learning-guards", help="where the tables go")
    p.add_argument(
        "--markdown", action="store_true", help="print only the Markdown tables of parts 1-3, 5"
    )
    return p


def main(argv: list[str] | None = None) -> None:
    report(build_parser().parse_args(argv))


if __name__ == "__main__":
    main()
