"""``territory train``: FQL invaders trained from zero tables (paper Algorithm 2)."""

from __future__ import annotations

import argparse
import importlib
import math
import threading
from pathlib import Path

from learning.cli import common, guards
from sim.util import stats

NAME = "train"
HELP = "train learning invaders: train-test runs of paper Algorithm 2"
DESCRIPTION = (
    "Train learning invaders (the paper's FQL or the fuzzy actor-critic) from fresh tables: "
    "--runs independent simulations of --epochs (one training game from random starts, one "
    "greedy test game each). Writes run-NN/qtable.npz, test_payoffs.csv, summary.json and "
    "figures to --out. --learn guard trains a learning guard against a fixed --invader, --learn "
    "both both sides (docs/rules.md §7)."
)


def add(p: argparse.ArgumentParser) -> None:
    """Declare the options of ``territory train`` on ``p``."""
    from learning.presets import GUARD_PRESETS, PRESETS
    from learning.train.config import LEARNERS
    from sim.core.policies import GUARDS

    p.add_argument(
        "--guard",
        choices=sorted(GUARDS),
        help="the guard the invader trains against (required with --learn invader)",
    )
    guards.add_train_options(p)
    common.add_teams(
        p, "one table shared by all invaders, against the optimal, optimal-r or irrational team"
    )
    p.add_argument(
        "--preset",
        choices=sorted({*PRESETS, *GUARD_PRESETS}),
        help="training settings (default: paper, the paper's FQL; improved: the actor-critic; "
        "with --learner only, that learner's preset; anywhere, anywhere-prior: from the whole "
        "arena, the latter from an analytic prior; with --learn guard or both, the guard "
        "preset of that name)",
    )
    p.add_argument(
        "--learner",
        choices=LEARNERS,
        help="fql (fuzzy Q-learning: preset paper) or facl (fuzzy actor-critic: preset "
        "improved) with its default settings (default: the preset's)",
    )
    p.add_argument("--runs", type=common.positive_int, help="independent simulations (default: 10)")
    p.add_argument(
        "--epochs", type=common.positive_int, help="epochs per simulation (default: 400)"
    )
    common.add_seed(p)
    p.add_argument(
        "--defuzz",
        choices=["arithmetic", "circular"],
        help="defuzzification (default: the preset's)",
    )
    for name in ("alpha", "gamma", "epsilon"):
        p.add_argument(
            f"--{name}-decay",
            type=common.decay_factor,
            metavar="F",
            help=f"per-epoch decay of {name}, in (0, 1] (default: the preset's)",
        )
    common.add_executor_args(p, "simulations (process: kinematic ones on threads)")
    common.add_backend_args(p, gui=False)
    common.add_out(p, "runs/train-GUARD-PRESET, -physics on the robots")
    p.add_argument(
        "--resume",
        action="store_true",
        help="continue the interrupted training run in --out: only unfinished simulations run",
    )
    p.add_argument(
        "--force", action="store_true", help="replace a different training run already in --out"
    )
    common.add_json(p)
    p.set_defaults(handler=_run_train)


def training_from_args(args: argparse.Namespace):
    """The TrainingConfig the train arguments describe (preset plus overrides)."""
    from dataclasses import replace

    from learning.presets import LEARNER_PRESETS, PRESETS, preset

    chosen = args.preset or LEARNER_PRESETS[args.learner or "fql"]
    if chosen not in PRESETS:  # a guard's preset only
        raise common.UsageError(
            f"--preset {chosen}: a guard's preset (--learn guard or both); an invader's is one "
            f"of {', '.join(sorted(PRESETS))}"
        )
    if args.learner is not None and PRESETS[chosen]().learner != args.learner:
        # A preset is one learner's settings: another learner under its name would be mislabelled.
        raise common.UsageError(
            f"--learner {args.learner}: the {chosen} preset is the {PRESETS[chosen]().learner} "
            f"learner (--preset {LEARNER_PRESETS[args.learner]} is {args.learner}'s)"
        )
    overrides = {
        "guard": args.guard,
        "seed": args.seed,
        "teams": args.teams,
        **guards.region_override(args),
    }
    if args.teams != "1v1":
        common.check_team_kinematic(args, "trains")
        if args.region != "paper":
            raise common.UsageError(f"--region: --teams {args.teams} starts in the paper's region")
    for name in ("runs", "epochs", "defuzz"):
        if getattr(args, name) is not None:
            overrides[name] = getattr(args, name)
    if args.backend == "physics":
        overrides["backend"] = "physics"
        overrides["physics"] = common.physics_params_from_args(args)
    config = preset(chosen, **overrides)
    if config.learner != "fql":
        for name in ("defuzz", "alpha_decay", "gamma_decay", "epsilon_decay"):
            if getattr(args, name) is not None:
                flag = "--" + name.replace("_", "-")
                raise common.UsageError(f"{flag}: only for the fql learner")
    decays = {
        f"{n}_decay": getattr(args, f"{n}_decay")
        for n in ("alpha", "gamma", "epsilon")
        if getattr(args, f"{n}_decay") is not None
    }
    if decays:
        schedule = replace(config.fql.schedule, **decays)
        config = replace(config, fql=replace(config.fql, schedule=schedule))
    return config


def _run_train(args: argparse.Namespace) -> int:
    from learning.experiments.runs.train import train

    if args.learn != "invader":
        if args.teams != "1v1":
            raise common.UsageError(f"--teams: {args.teams} trains learning invaders only")
        return guards.run_guard_train(args)
    if args.guard is None:
        raise common.UsageError("--guard: required with --learn invader (optimal, ...)")
    guards.check_invader_only(args)
    common.check_backend_args(args)
    common.check_executor_args(args)
    if args.resume and args.force:
        raise common.UsageError("--force: not with --resume")
    config = training_from_args(args)
    suffix = "-physics" if config.backend == "physics" else ""
    suffix += "" if config.teams == "1v1" else f"-{config.teams}"
    out = args.out or Path(f"runs/train-{config.guard}-{config.preset}{suffix}")
    # Matplotlib loads while the simulations run (they release the GIL): off the critical path.
    threading.Thread(target=importlib.import_module, args=("sim.plotting",), daemon=True).start()
    with common.Progress(total=config.runs * config.epochs, unit="epoch", desc="train") as bar:
        _, summary = train(
            config,
            out,
            resume=args.resume,
            force=args.force,
            progress=bar.to,
            **common.executor_options(args),
        )
    if args.json:
        common.print_json(summary)
    elif config.teams != "1v1":
        _print_team_summary(summary)
    else:
        _print_train_summary(summary)
    return 0


def _sd(s: dict) -> str:
    """`` +- SD`` over the runs, or ``(1 run)`` where one run has no spread."""
    sd = s["std"]
    return " (1 run)" if sd is None or math.isnan(sd) else f" +- {sd:.3f}"


def _print_team_summary(s: dict) -> None:
    print(
        f"{s['teams']}: {s['learner'].upper()} invaders sharing one table vs the {s['guard']} "
        f"guard team ({s['preset']}, {s['backend']}), {s['runs']} runs x {s['epochs']} epochs "
        f"in {s['wall_s']:.2f} s"
    )
    print(
        f"  final team payoff : {s['mean']:.3f}{_sd(s)} (pairwise-NE team "
        f"{s['ne_payoff']:.3f}, a benchmark, not an equilibrium of the team game)"
    )
    print(f"  reached (mean)    : {s['reached_mean']:.2f} of {s['teams'].split('v')[0]}")
    for guard, e in s["evaluation"].items():
        print(
            f"  greedy vs {guard:10s}: {e['mean']:.3f} (NE team {e['ne_payoff']:.3f}), "
            f"reached {sum(e['reached'])} over {len(e['reached'])} tables"
        )
    print(f"  wrote {Path(s['files']['curves']).parent}/")


def _print_train_summary(s: dict) -> None:
    setting = s["defuzz"] if s["learner"] == "fql" else "actor-critic"
    print(
        f"{s['learner'].upper()} vs {s['guard']} guard ({s['preset']}, {setting}, {s['backend']}), "
        f"{s['runs']} runs x {s['epochs']} epochs in {s['wall_s']:.2f} s"
    )
    print(f"  final test payoff : {s['mean']:.3f}{_sd(s)} (NE invader {s['ne_payoff']:.3f})")
    print(f"  runs reaching     : {s['runs_reaching']} / {s['runs']}")
    r = s["reach_test"]
    print(f"  reach test (7,7)  : {r['reached']} / {r['of']} reached vs the optimal guard")
    for name, rec in s.get("regret", {}).items():
        for guard, by in rec.items():
            if guard == "n_starts":
                continue
            b, n = by["to_best_analytic"], by["to_benchmark"]
            beats = b["beats_every_analytic"]["mean"]
            print(
                f"  regret on {name} ({rec['n_starts']} starts) vs {guard}: to the best analytic "
                f"{stats.compact_interval(b['mean'], 3)}, p90 {b['p90']['mean']:.3f}, beats "
                f"every analytic on {100 * beats:.1f} % of starts; to NE {n['mean']['mean']:.3f}"
            )
    print(f"  wrote {Path(s['files']['curves']).parent}/")
