"""The learning guard's command-line options (``territory train --learn guard|both``).

Not a command of its own: :mod:`learning.cli.train` declares these options and hands a
``--learn guard`` or ``--learn both`` run to :func:`run_guard_train`.
"""

from __future__ import annotations

import argparse
import os
from pathlib import Path
from typing import Any

from learning.cli import common

LEARN_CHOICES = ("invader", "guard", "both")
"""``--learn``: which side learns (default: the invader, the paper's protocol)."""
CURVE_POINTS = 8
"""``--curve-points``: epochs (besides the start) the co-learned pair is judged at by default."""


def add_train_options(p: argparse.ArgumentParser) -> None:
    """``--learn``, ``--invader``, ``--region``, ``--frame`` and ``--br-seeds`` on ``p``."""
    from sim.core.policies import FIXED_INVADERS
    from sim.core.starts import REGIONS

    p.add_argument(
        "--learn",
        choices=LEARN_CHOICES,
        default="invader",
        help="who learns: the invader (default), the guard against --invader, or both sides "
        "from the same games (docs/rules.md §7)",
    )
    p.add_argument(
        "--invader",
        choices=sorted(FIXED_INVADERS),
        help="the fixed invader a learning guard trains against (--learn guard; default: ne)",
    )
    p.add_argument(
        "--region",
        choices=sorted(REGIONS),
        default="paper",
        help="training starts: the paper's boxes (default) or anywhere in the arena under the "
        "start rules (docs/rules.md §1)",
    )
    common.add_frame(p)
    p.add_argument(
        "--br-seeds",
        type=common.non_negative_int,
        metavar="N",
        help="--learn both: best responses trained per run, side and start set for the "
        "exploitability (default: 3; 0 skips the exploitability)",
    )
    p.add_argument(
        "--curve-points",
        type=common.non_negative_int,
        metavar="N",
        help="--learn both: judge the pair against the analytic responses at N evenly spaced "
        f"epochs and before learning: exploitability_curve.png (default: {CURVE_POINTS}; 0: none)",
    )
    p.add_argument(
        "--judge-starts",
        metavar="LIST",
        help="--learn both: the start sets the exploitability is judged on, comma-separated "
        "from test, arena, contested (default: test,arena)",
    )


def region_override(args: argparse.Namespace) -> dict[str, Any]:
    """``{"region": ...}`` for ``--region arena``; nothing for the default region."""
    from sim.core.starts import REGIONS

    return {} if args.region == "paper" else {"region": REGIONS[args.region]}


def check_invader_only(args: argparse.Namespace) -> None:
    """Refuse the guard's options on an invader's training run."""
    for flag in ("invader", "frame", "br_seeds", "judge_starts", "curve_points"):
        if getattr(args, flag) is not None:
            name = "--" + flag.replace("_", "-")
            raise common.UsageError(f"{name}: only with --learn guard or --learn both")


def guard_config_from_args(args: argparse.Namespace):
    """The :class:`~learning.train.guard.GuardTrainingConfig` the arguments describe."""
    from learning.presets import GUARD_PRESETS, guard_preset

    for flag in ("guard", "defuzz", "alpha_decay", "gamma_decay", "epsilon_decay"):
        if getattr(args, flag, None) is not None:
            name = "--" + flag.replace("_", "-")
            raise common.UsageError(f"{name}: not with --learn {args.learn}")
    if args.backend != "kinematic":
        raise common.UsageError(f"--backend: --learn {args.learn} trains on the kinematic model")
    if args.resume:
        raise common.UsageError(f"--resume: not with --learn {args.learn} (rerun with --force)")
    if args.learn == "both" and args.invader is not None:
        raise common.UsageError("--invader: only with --learn guard (both sides learn here)")
    chosen = args.preset or ("improved" if args.learner == "facl" else "paper")
    if chosen not in GUARD_PRESETS:
        raise common.UsageError(
            f"--preset {chosen}: with --learn {args.learn} one of {', '.join(GUARD_PRESETS)}"
        )
    if args.learner is not None and GUARD_PRESETS[chosen]().learner != args.learner:
        raise common.UsageError(
            f"--learner {args.learner}: the {chosen} guard preset is the "
            f"{GUARD_PRESETS[chosen]().learner} learner"
        )
    overrides: dict[str, Any] = {"learn": args.learn, "seed": args.seed, **region_override(args)}
    for name in ("runs", "epochs", "invader", "frame"):
        if getattr(args, name) is not None:
            overrides[name] = getattr(args, name)
    return guard_preset(chosen, **overrides)


def run_guard_train(args: argparse.Namespace) -> int:
    """``territory train --learn guard|both``: train, write, print (or ``--json``)."""
    from learning.experiments.runs.guard import train_guards

    config = guard_config_from_args(args)
    if args.executor != "process":
        raise common.UsageError(f"--executor: --learn {args.learn} runs on local threads")
    who = config.invader if config.learn == "guard" else "both"
    out = args.out or Path(f"runs/train-guard-{who}-{config.preset}")
    br = 3 if args.br_seeds is None else args.br_seeds
    judge = judge_sets(args)
    if args.curve_points is not None and config.learn != "both":
        raise common.UsageError("--curve-points: only with --learn both")
    points = CURVE_POINTS if args.curve_points is None else args.curve_points
    summary = train_guards(
        config,
        out,
        workers=args.workers or os.cpu_count() or 1,
        force=args.force,
        br_seeds=br,
        judge=judge,
        curve_points=points if config.learn == "both" else 0,
    )
    if args.json:
        common.print_json(summary)
    else:
        print_guard_summary(summary)
    return 0


def judge_sets(args: argparse.Namespace) -> tuple[str, ...]:
    """The start sets of ``--judge-starts`` (default ``test,arena``), checked."""
    from learning.experiments.judge.league import START_SETS

    if args.judge_starts is None:
        return ("test", "arena")
    if args.learn != "both":
        raise common.UsageError("--judge-starts: only with --learn both")
    names = tuple(n.strip() for n in args.judge_starts.split(","))
    for n in names:
        if n not in START_SETS:
            raise common.UsageError(
                f"--judge-starts: {n!r} is not a start set; allowed: {', '.join(START_SETS)}"
            )
    if len(set(names)) != len(names):
        raise common.UsageError("--judge-starts: a start set is listed twice")
    return names


def print_guard_summary(s: dict[str, Any]) -> None:
    """The human-readable lines of a guard training run."""
    iv = s["interval"]
    half = "" if iv["half_width"] is None else f" +- {iv['half_width']:.3f} (95 %)"
    side = f"vs the {s['invader']} invader" if s["learn"] == "guard" else "co-learned with invader"
    print(
        f"{s['learner'].upper()} guard {side} ({s['preset']}, {s['frame']} frame, "
        f"{s['region']} region), {s['runs']} runs x {s['epochs']} epochs; prior: {s['prior']}"
    )
    print(f"  final test payoff : {s['mean']:.3f}{half} (the guard maximises)")
    fixed = s["fixed_guards"]
    print(
        f"  fixed guards      : optimal {fixed['optimal']:.3f}, optimal-r {fixed['optimal-r']:.3f}"
        f", irrational {fixed['irrational']:.3f}"
        + (" (vs the NE invader)" if s["learn"] == "both" else "")
    )
    print(f"  runs above optimal: {s['runs_above_optimal']} / {s['runs']}")
    if "frozen_vs_analytic" in s:
        fa = s["frozen_vs_analytic"]
        print(
            f"  frozen guard vs NE invader   : {fa['guard_vs_ne_invader']['mean']:.3f}; "
            f"frozen invader vs optimal guard: {fa['invader_vs_optimal_guard']['mean']:.3f} "
            f"(NE vs optimal {fa['ne_vs_optimal']:.3f})"
        )
    if "exploitability" in s:
        ex = s["exploitability"]
        k = ex["best_responses_per_run"]
        for name in ("test", "arena", "contested"):
            if name not in ex:
                continue
            rec = ex[name]
            print(
                f"  exploitability on {name} ({rec['n_starts']} starts; responses: the "
                f"co-learned opponent, every analytic strategy, {k} trained per run):"
            )
            for side_name in ("guard", "invader", "nash_conv"):
                e = rec[side_name]
                hw = "" if e["half_width"] is None else f" +- {e['half_width']:.3f}"
                by = ""
                if "by" in e:
                    top = ", ".join(f"{w} {100 * v:.0f} %" for w, v in list(e["by"].items())[:3])
                    by = f"; by {top}"
                what = "NashConv" if side_name == "nash_conv" else f"of the {side_name}"
                print(f"    {what:<15}: {e['mean']:.3f}{hw} (over {len(e['per_run'])} runs{by})")
    if "co_learning_curve" in s:
        curve = s["co_learning_curve"]
        for name in (k for k in curve if isinstance(curve[k], dict)):
            values = curve[name]["nash_conv"]["mean"]
            points = ", ".join(
                f"{e}: {v:.3f}" for e, v in zip(curve["epochs"], values, strict=True)
            )
            print(f"  NashConv on {name} over training (analytic responses), epoch: {points}")
    print(f"  wrote {Path(s['files']['summary']).parent}/")


def guard_table_from_args(args: argparse.Namespace):
    """The guard table of ``--guard table --guard-qtable F`` (None for a fixed guard)."""
    from learning.qtable import load_qtable

    if args.guard != "table":
        if args.guard_qtable is not None:
            raise common.UsageError("--guard-qtable: only with --guard table")
        return None
    if args.guard_qtable is None:
        raise common.UsageError("--guard table: needs --guard-qtable FILE")
    return load_qtable(args.guard_qtable, role="guard")


def guard_policy(args: argparse.Namespace, config, rng, compiled: bool = True):
    """The guard policy ``--guard`` names: a fixed strategy or a learned table played greedily.

    ``rng`` breaks a learned FQL guard's ties; ``compiled=False``: plain Python (the same
    numbers; a fixed strategy only, a learned guard is always compiled).
    """
    from sim.core.policies import Guard

    table = guard_table_from_args(args)
    if table is None:
        return Guard(config, args.guard, compiled=compiled)
    return table.greedy_guard(config, rng)


def run_regret(args: argparse.Namespace, table, guard_table) -> int:
    """``territory evaluate --starts arena|contested``: the regret to the best analytic invader.

    Against the chosen ``--guard`` and both the NE-based and the radius-aware guard, per
    start: ``regret.csv`` (every analytic invader's payoff beside the learner's),
    ``regret_map.png`` (over the invader's start, vs ``--guard``), ``summary.json``.
    """
    from learning.experiments.judge.evaluate import MARKER, check_evaluation_out
    from learning.experiments.judge.league import ARENA_SEED
    from learning.experiments.judge.regret import (
        REGRET_COLUMNS,
        REGRET_GUARDS,
        judged_regret,
        plot_regret_map,
    )
    from sim.util import atomic

    flag = f"--starts {args.starts}"
    if args.backend != "kinematic":
        raise common.UsageError(f"{flag}: on the kinematic model only (--backend)")
    if guard_table is not None:
        raise common.UsageError(
            f"{flag}: against a fixed --guard (a learned guard's regret: territory league)"
        )
    out = args.out or Path(f"runs/evaluate-{args.starts}-{args.guard}")
    check_evaluation_out(out, args.force)
    opponents = tuple(dict.fromkeys((args.guard, *REGRET_GUARDS)))
    workers = args.workers or os.cpu_count() or 1
    result = judged_regret(table, args.starts, opponents, args.games, workers=workers)
    rows = result.pop("rows")
    result["arena_seed"] = ARENA_SEED
    result["qtable"] = str(args.qtable) if args.qtable is not None else None
    result["invader"] = args.invader or "table"
    with atomic.staged_dir(out) as stage:
        lines = [",".join(REGRET_COLUMNS)]
        lines += [",".join(v if isinstance(v, str) else f"{v:.17g}" for v in r) for r in rows]
        atomic.write_text(stage / "regret.csv", "\n".join(lines) + "\n")
        plot_regret_map(table, args.guard, stage / "regret_map.png")
        result["files"] = {
            name: str(out / name) for name in ("regret.csv", "regret_map.png", "summary.json")
        }
        atomic.write_json(stage / MARKER, {"kind": "evaluation", "backend": "kinematic"})
        atomic.write_json(stage / "summary.json", result)
    if args.json:
        common.print_json(result)
        return 0
    print(
        f"{result['n_starts']} {args.starts} starts: regret to the best analytic invader per "
        "start (ne, ne-r, straight; to NE alone beside it)"
    )
    for g, r in result["guards"].items():
        b, n = r["to_best_analytic"], r["to_benchmark"]
        hw = "" if b["half_width"] is None else f" +- {b['half_width']:.3f}"
        print(
            f"  vs {g:<10}: payoff {r['mean_payoff']:.3f}; regret {b['mean']:.3f}{hw}, p90 "
            f"{b['p90']:.3f}, max {b['max']:.3f}; beats every analytic on "
            f"{100 * b['beats_every_analytic']:.1f} % of starts; to NE {n['mean']:.3f}"
        )
    print(f"wrote {out}/")
    return 0
