"""Deep RL beside the fuzzy learners: Stable-Baselines3's PPO (or SAC) trains an invader through
the batched game on the kinematic model; each policy is then judged as the tables
are (:mod:`learning.experiments.runs.policy_eval`): from the paper's test start against every
analytic guard, by its regret on the league's ``arena`` and ``contested`` sets (a stream no
training draws from), and on the robots against the model with the robots' start jitter.

The games are ``GuardingTerritory-v0``'s with the options deep RL libraries expect
(``action="continuous", action_scale="unit", dtype="float32"``: a float32 ``Box(-1, 1)`` for
the heading ``pi a``, float32 observations ``(theta, d1, d2)``), each decision held ``--hold``
control periods (the rewards summed), random starts from the paper's training region (or the
whole arena, ``--region arena``), the optimal guard; ``--envs`` of them are stepped at once
through the batched game (:class:`sim.envs.sb3.BatchVecEnv`, one compiled call a step).
``--steps`` is the budget in decisions (SB3's ``total_timesteps``); the
algorithm's settings are SB3's defaults (no tuning) but PPO's rollout, ``--rollout`` decisions
over all the games (SB3's 2,048 of one env by default: the games change how fast a rollout is
collected, not how often PPO learns), on the CPU with one torch thread per
process, ``--jobs`` seeds at a time. Each trained policy is saved (``OUT/ALGO-seedS.zip``, with
``OUT/ALGO-seedS.json``: its training figures and its evaluation, every judged start's payoffs
among them); ``OUT/ALGO-summary.json`` holds every record and the NE invader's figures from
the same starts and games. ``--evaluate-only`` judges the saved policies again without
training; ``--resume DIR`` trains DIR's policies ``--steps`` decisions more (a second leg),
into ``--out``; ``--markdown`` prints the table of a saved summary. A saved policy is also a
``territory league`` entrant (``--invaders ne,OUT/ppo-seed100.zip``).

    pip install .[deep]
    python scripts/examples/train_sb3.py --seeds 100 101 102 --steps 150000 --hold 25 --envs 16
"""

from __future__ import annotations

import argparse
import json
import multiprocessing
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any

from learning.cli.common import UsageError, non_negative_int, positive_int, script_parser
from learning.deep_policy import (
    DEEP_ALGOS,
    DEEP_ENV,
    INSTALL,
    load_deep_policy,
    record_path,
    sb3_class,
)
from learning.experiments.runs import policy_eval
from sim.util import atomic

ENVS = 16
"""Games stepped at once by default [-]."""
ROLLOUT = 2048
"""PPO's decisions per update over all games: SB3's ``n_steps`` default for one env [-]."""


def require_sb3() -> Any:
    """The ``stable_baselines3`` module, or a one-line :class:`UsageError` with the install."""
    try:
        import stable_baselines3
    except ImportError:
        raise UsageError(
            "scripts/examples/train_sb3.py needs the optional dependency stable-baselines3: "
            + INSTALL
        ) from None
    return stable_baselines3


def make_env(hold: int, envs: int = ENVS, region: str = "paper", seed: int = 0):
    """The training games: ``envs`` at once through the batch, random starts, optimal guard.

    ``region``: ``paper`` (the paper's training region) or ``arena``; the games are seeded
    ``10000 seed + b`` (apart from every other policy's), the deep options of ``DEEP_ENV``.
    """
    from sim.envs.sb3 import BatchVecEnv
    from sim.envs.vector import make_batch

    starts = {"paper": "training", "arena": "arena"}[region]
    batch = make_batch(envs, learn="invader", guard="optimal", starts=starts, hold=hold,
                       seed=10_000 * seed, threads=1, **DEEP_ENV)  # fmt: skip
    return BatchVecEnv(batch)


def policy_path(out: Path, algo: str, seed: int) -> Path:
    return out / f"{algo}-seed{seed}.zip"


def train_one(
    algo: str,
    seed: int,
    steps: int,
    hold: int,
    out: str,
    position: int = 0,
    resume: str | None = None,
    envs: int = ENVS,
    region: str = "paper",
    rollout: int = ROLLOUT,
) -> dict[str, Any]:
    """Train one policy with SB3's defaults on ``envs`` games at once; save it atomically.

    Returns its training figures. PPO collects ``rollout`` decisions per update over all the
    games (``n_steps = rollout // envs`` each), so that ``envs`` changes how fast it collects
    them, not how often it learns.

    ``resume``: the directory of an earlier run whose policy of this seed trains ``steps``
    decisions more (a further leg: the environment starts a new game, the generators are
    seeded again with ``seed + 10000 * leg``); its figures add up over the legs.
    """
    import torch
    from tqdm import tqdm

    require_sb3()
    from stable_baselines3.common.callbacks import BaseCallback

    torch.set_num_threads(1)

    class Bar(BaseCallback):
        def _on_training_start(self) -> None:
            self.bar = tqdm(
                total=steps, desc=f"{algo} seed {seed}", unit="dec", position=position, leave=True
            )

        def _on_step(self) -> bool:
            self.bar.update(self.training_env.num_envs)
            return True

        def _on_training_end(self) -> None:
            self.bar.close()

    env = make_env(hold, envs, region, seed)
    cls = sb3_class(algo)
    before = {"decisions": 0, "control_steps": 0, "wall_s": 0.0, "legs": 0}
    kwargs = {"n_steps": max(1, rollout // envs)} if algo == "ppo" else {}
    if resume is None:
        model = cls("MlpPolicy", env, seed=seed, device="cpu", verbose=0, **kwargs)
    else:
        earlier = json.loads(record_path(policy_path(Path(resume), algo, seed)).read_text())
        before = {k: earlier.get(k, v) for k, v in before.items()}
        before["legs"] = earlier.get("legs", 1)
        model = cls.load(policy_path(Path(resume), algo, seed), env=env, device="cpu")
        model.set_random_seed(seed + 10_000 * before["legs"])
    # SB3 seeds the games seed + b; these are apart from every other policy's.
    env.seed(10_000 * seed + 1_000 * before["legs"])
    t0 = time.perf_counter()
    model.learn(total_timesteps=steps, callback=Bar(), reset_num_timesteps=resume is None)
    wall = time.perf_counter() - t0
    path = policy_path(Path(out), algo, seed)
    with atomic.atomic_path(path) as tmp:
        model.save(tmp)
    env.close()
    return {
        "algo": algo,
        "seed": seed,
        "budget": steps,
        "decisions": int(model.num_timesteps),
        "hold": hold,
        "control_steps": before["control_steps"] + env.control_steps,
        "envs": envs,
        "rollout": kwargs["n_steps"] * envs if kwargs else None,  # PPO's only
        "region": region,
        "wall_s": before["wall_s"] + wall,
        "legs": before["legs"] + 1,
        "resumed_from": resume,
        "policy": str(path),
    }


def evaluate_saved(
    path: str, robot_games: int, robot_seed: int, games: int | None = None, workers: int = 1
) -> dict[str, Any]:
    """A saved policy's figures (:func:`learning.experiments.runs.policy_eval.evaluate`), greedy."""
    return policy_eval.evaluate(
        load_deep_policy(path), robot_games, robot_seed, workers=workers, games=games
    )


def run_seed(args: dict[str, Any], seed: int, position: int) -> dict[str, Any]:
    """Train (unless evaluating only) and evaluate one seed; write ``ALGO-seedS.json``.

    The record holds the training figures and, under ``evaluation``, every judged start's
    payoffs and every robot game's (the per-start rows of ``arena`` and ``contested``).
    """
    policy = policy_path(Path(args["out"]), args["algo"], seed)
    record_file = record_path(policy)
    if args["evaluate_only"]:
        record = json.loads(record_file.read_text())
        record["policy"] = str(policy)
    else:
        record = train_one(
            args["algo"], seed, args["steps"], args["hold"], args["out"], position,
            args["resume"], args["envs"], args["region"], args["rollout"],
        )  # fmt: skip
        # The record names the algorithm and hold before evaluation loads the policy by it.
        atomic.write_json(record_file, record)
    record["evaluation"] = evaluate_saved(
        record["policy"], args["robot_games"], args["robot_seed"], args["games"]
    )
    atomic.write_json(record_file, record)
    return record


def build_parser() -> argparse.ArgumentParser:
    parser = script_parser(__doc__)
    parser.add_argument(
        "--algo", choices=DEEP_ALGOS, default="ppo", help="SB3 algorithm (defaults)"
    )
    parser.add_argument(
        "--seeds",
        type=int,
        nargs="+",
        default=[100, 101, 102],
        help="training seeds, one policy each",
    )
    parser.add_argument(
        "--steps",
        type=positive_int,
        default=300_000,
        help="budget per policy in decisions (SB3 total_timesteps)",
    )
    parser.add_argument(
        "--hold",
        type=positive_int,
        default=25,
        help="control periods (10 ms) each decision is held",
    )
    parser.add_argument(
        "--envs",
        type=positive_int,
        default=ENVS,
        help="games stepped at once (the batched game, one compiled call a step)",
    )
    parser.add_argument(
        "--rollout",
        type=positive_int,
        default=ROLLOUT,
        help="PPO: decisions per update over all games (n_steps = rollout // envs)",
    )
    parser.add_argument(
        "--region",
        choices=("paper", "arena"),
        default="paper",
        help="training starts: the paper's region or anywhere in the arena",
    )
    parser.add_argument(
        "--jobs",
        type=positive_int,
        default=1,
        help="seeds trained at once (processes, one torch thread each)",
    )
    parser.add_argument(
        "--games",
        type=positive_int,
        default=None,
        help="judge on the first N starts of the arena and contested sets (default: all)",
    )
    parser.add_argument(
        "--robot-seed",
        type=int,
        default=policy_eval.ROBOT_SEED,
        help="root seed of the robot games (start jitter, tracker noise)",
    )
    parser.add_argument(
        "--robot-games",
        type=non_negative_int,
        default=10,
        help="games on the robots (physics backend) per policy; 0 skips them",
    )
    parser.add_argument(
        "--out",
        type=Path,
        default=Path("runs/sb3"),
        help="directory of the policies and their figures",
    )
    parser.add_argument(
        "--resume",
        type=Path,
        default=None,
        help="directory of an earlier run: its policies train --steps decisions more",
    )
    parser.add_argument(
        "--markdown",
        action="store_true",
        help="print the Markdown table of the summary saved in --out (no training, no games)",
    )
    parser.add_argument(
        "--evaluate-only",
        action="store_true",
        help="evaluate the policies saved in --out, without training",
    )
    return parser


def _regret(evaluation: dict[str, Any], name: str, guard: str) -> dict[str, Any]:
    return evaluation[name]["guards"][guard]


def report(records: list[dict[str, Any]], ne: dict[str, Any]) -> list[str]:
    """The per-seed and mean lines the script prints."""
    guards = policy_eval.REGRET_GUARDS
    lines = [
        "seed  test vs optimal (outcome)  contested regret "
        + " / ".join(guards)
        + "   robots (gap to model)   decisions   control steps   wall [s]"
    ]
    for r in records:
        e = r["evaluation"]
        rob = e.get("robots")
        robots = f"{rob['mean']:.3f} ({rob['gap']['mean']:+.3f})" if rob else "-"
        regrets = " / ".join(
            f"{_regret(e, 'contested', g)['to_best_analytic']['mean']:.3f}" for g in guards
        )
        test = e["test"]["optimal"]
        lines.append(
            f"{r['seed']:<5} {test['payoff']:.3f} ({test['outcome']:<8})"
            f"         {regrets:<25} {robots:<23} {r['decisions']:>9,}   {r['control_steps']:>13,}"
            f"   {r['wall_s']:8.0f}"
        )
    n = len(records)
    summ = policy_eval.summarise
    lines.append(f"mean over {n} seeds (95 % t interval over seeds):")
    for g in ("optimal", "optimal-r"):
        tests = summ([r["evaluation"]["test"][g]["payoff"] for r in records])
        lines.append(
            f"  test payoff vs {g:<9}       : {tests}   (NE invader {ne['test'][g]['payoff']:.3f})"
        )
    for name in policy_eval.JUDGE_SETS:
        for g in guards:
            per = [_regret(r["evaluation"], name, g) for r in records]
            regret = summ([p["to_best_analytic"]["mean"] for p in per])
            pay = summ([p["mean_payoff"] for p in per])
            won = summ([100 * p["to_best_analytic"]["beats_every_analytic"] for p in per], 1)
            ne_r = _regret(ne, name, g)
            lines.append(
                f"  {name} ({ne[name]['n_starts']}) vs {g}: payoff {pay}, regret {regret}, "
                f"beats every analytic on {won} % of starts   (NE invader payoff "
                f"{ne_r['mean_payoff']:.3f}, regret {ne_r['to_best_analytic']['mean']:.3f})"
            )
    if all("robots" in r["evaluation"] for r in records):
        rob = summ([r["evaluation"]["robots"]["mean"] for r in records])
        gap = summ([r["evaluation"]["robots"]["gap"]["mean"] for r in records])
        lines.append(
            f"  robots payoff vs optimal      : {rob}   (NE invader {ne['robots']['mean']:.3f},"
            " the same games)"
        )
        lines.append(
            f"  robots minus jittered model   : {gap}   (NE invader "
            f"{ne['robots']['gap']['mean']:+.3f})"
        )
    steps = summ([r["control_steps"] for r in records], 0)
    lines.append(f"  control steps                 : {steps}")
    lines.append(f"  wall [s] per policy           : {summ([r['wall_s'] for r in records], 0)}")
    return lines


def _brief(record: dict[str, Any]) -> dict[str, Any]:
    """A policy's record without its per-start rows (they are in its own ``ALGO-seedS.json``)."""
    e = record["evaluation"]
    brief = {k: ({**v, "rows": None} if "rows" in v else v) for k, v in e.items()}
    return {**record, "evaluation": brief, "rows_in": f"{record['algo']}-seed{record['seed']}.json"}


def _cells(e: dict[str, Any]) -> list[str]:
    """One policy's (or NE's) figures as the Markdown table's cells."""
    out = [f"{e['test'][g]['payoff']:.3f}" for g in ("optimal", "optimal-r")]
    for name in policy_eval.JUDGE_SETS:
        for g in policy_eval.REGRET_GUARDS:
            r = _regret(e, name, g)["to_best_analytic"]
            out.append(f"{r['mean']:.3f} ({100 * r['beats_every_analytic']:.0f} %)")
    rob = e.get("robots")
    out.append(f"{rob['mean']:.3f}; {rob['gap']['mean']:+.3f}" if rob else "-")
    return out


def markdown(summary: dict[str, Any]) -> str:
    """The Markdown table of a run's summary (``ALGO-summary.json``): a row per policy, the
    mean over policies (95 % t interval), and the NE invader from the same starts and games."""
    records, ne = summary["runs"], summary["ne"]
    n_arena = ne["arena"]["n_starts"]
    n_cont = ne["contested"]["n_starts"]
    robots = ne.get("robots", {})
    head = [
        "invader",
        "test vs optimal",
        "test vs optimal-r",
        *[
            f"{name} ({n_arena if name == 'arena' else n_cont}) regret vs {g} (beats all)"
            for name in policy_eval.JUDGE_SETS
            for g in policy_eval.REGRET_GUARDS
        ],
        f"robots vs optimal ({len(robots.get('payoffs', []))} games); minus jittered model",
    ]
    rows = [head, ["---"] * len(head)]
    for r in records:
        rows.append([f"{r['algo'].upper()} seed {r['seed']}", *_cells(r["evaluation"])])
    means = [f"mean of {len(records)} (95 % t)"]
    evs = [r["evaluation"] for r in records]
    summ = policy_eval.summarise
    means += [summ([e["test"][g]["payoff"] for e in evs]) for g in ("optimal", "optimal-r")]
    for name in policy_eval.JUDGE_SETS:
        for g in policy_eval.REGRET_GUARDS:
            means.append(summ([_regret(e, name, g)["to_best_analytic"]["mean"] for e in evs]))
    if all("robots" in e for e in evs):
        rob = summ([e["robots"]["mean"] for e in evs])
        gap = summ([e["robots"]["gap"]["mean"] for e in evs])
        means.append(f"{rob}; {gap}")
    else:
        means.append("-")
    rows.append(means)
    rows.append(["NE invader", *_cells(ne)])
    return "\n".join("| " + " | ".join(row) + " |" for row in rows)


def main(argv: list[str] | None = None) -> None:
    parser = build_parser()
    args = parser.parse_args(argv)
    if args.markdown:
        path = args.out / f"{args.algo}-summary.json"
        try:
            print(markdown(json.loads(path.read_text())))
        except (OSError, ValueError, KeyError) as err:
            parser.error(f"--markdown: {path} is not a summary of this script ({err})")
        return
    try:
        require_sb3()
    except UsageError as err:
        parser.error(str(err))
    args.out.mkdir(parents=True, exist_ok=True)
    job = {**vars(args), "out": str(args.out), "resume": args.resume and str(args.resume)}
    if args.jobs == 1 or len(args.seeds) == 1:
        records = [run_seed(job, s, 0) for s in args.seeds]
    else:
        spawn = multiprocessing.get_context("spawn")
        with ProcessPoolExecutor(min(args.jobs, len(args.seeds)), mp_context=spawn) as pool:
            futures = [
                pool.submit(run_seed, job, s, k % args.jobs) for k, s in enumerate(args.seeds)
            ]
            records = [f.result() for f in futures]
    ne = policy_eval.evaluate_ne(
        robot_games=args.robot_games, robot_seed=args.robot_seed, games=args.games
    )
    lines = report(records, ne)
    atomic.write_json(
        args.out / f"{args.algo}-summary.json", {"runs": [_brief(r) for r in records], "ne": ne}
    )
    if args.evaluate_only:
        trained = f"the policies saved in {args.out}"
    else:
        more = f" more from {args.resume}" if args.resume else ""
        trained = f"hold {args.hold}, a budget of {args.steps:,} decisions a policy{more}"
    print(
        f"{args.algo.upper()} (SB3 defaults), {trained}; judged from the test start, the arena "
        f"and contested sets, and {args.robot_games} robot games (seed {args.robot_seed})"
    )
    print("\n".join(lines))


if __name__ == "__main__":
    main()
