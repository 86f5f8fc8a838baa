"""Deep RL beside the fuzzy learners: Stable-Baselines3's PPO (or SAC) trains an invader through
the Gymnasium environment on the kinematic model, then it is evaluated as the toolkit's tables
are (greedy from the paper's test start vs the guard, from random training-region starts beside
the NE invader, and on the robots).

The environment is ``GuardingTerritory-v0`` with the options deep RL libraries expect
(``action="continuous", action_scale="unit", dtype="float32"``: a float32 ``Box(-1, 1)`` for
the heading ``pi a``, float32 observations ``(theta, d1, d2)``), each decision held ``--hold``
control periods (the rewards summed), random starts from the paper's training region, the
optimal guard. ``--steps`` is the budget in decisions (SB3's ``total_timesteps``); the
algorithm's settings are SB3's defaults (no tuning), on the CPU with one torch thread per
process, ``--jobs`` seeds at a time. Each trained policy is saved (``OUT/ALGO-seedS.zip``, with
``OUT/ALGO-seedS.json``: its training figures and evaluation); ``--evaluate-only`` evaluates
the saved policies again without training; ``--resume DIR`` trains DIR's policies ``--steps``
decisions more (a second leg), into ``--out``.

    pip install .[deep]
    python scripts/train_sb3.py --seeds 100 101 102 --steps 300000 --hold 25 --jobs 2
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
from learning.experiments import policy_eval
from sim import atomic

ALGOS = ("ppo", "sac")
"""The algorithms: PPO (any action space) and SAC (continuous actions only, as here)."""
INSTALL = "pip install .[deep]"


def require_sb3() -> Any:
    """The ``stable_baselines3`` module, or a one-line :class:`UsageError` with the install."""
    try:
        import stable_baselines3
    except ImportError:
        raise UsageError(
            f"scripts/train_sb3.py needs the optional dependency stable-baselines3: {INSTALL}"
        ) from None
    return stable_baselines3


class ControlSteps:
    """Counts the control periods an environment plays (``info["steps"]`` between resets)."""

    def __init__(self) -> None:
        self.total = 0
        self._game = 0

    def reset(self) -> None:
        self._game = 0

    def step(self, info: dict[str, Any]) -> None:
        self.total += info["steps"] - self._game
        self._game = info["steps"]


def make_env(hold: int, counter: ControlSteps | None = None):
    """The training environment: random training-region starts, optimal guard, deep options."""
    import gymnasium as gym

    from sim.envs import GuardingTerritoryEnv

    env = GuardingTerritoryEnv(start="random", hold=hold, **policy_eval.DEEP_ENV)
    if counter is None:
        return env

    class Counted(gym.Wrapper):
        def reset(self, **kwargs):
            counter.reset()
            return self.env.reset(**kwargs)

        def step(self, action):
            result = self.env.step(action)
            counter.step(result[4])
            return result

    return Counted(env)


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
) -> dict[str, Any]:
    """Train one policy with SB3's defaults; save it atomically; its training figures.

    ``resume``: the directory of an earlier run whose policy of this seed trains ``steps``
    decisions more (a further leg: the environment starts a new game, the generators are
    seeded again with ``seed + 10000 * leg``); its figures add up over the legs.
    """
    import torch
    from tqdm import tqdm

    sb3 = require_sb3()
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

    counter = ControlSteps()
    env = make_env(hold, counter)
    cls = {"ppo": sb3.PPO, "sac": sb3.SAC}[algo]
    before = {"decisions": 0, "control_steps": 0, "wall_s": 0.0, "legs": 0}
    if resume is None:
        model = cls("MlpPolicy", env, seed=seed, device="cpu", verbose=0)
    else:
        earlier = json.loads((Path(resume) / f"{algo}-seed{seed}.json").read_text())
        before = {k: earlier.get(k, v) for k, v in before.items()}
        before["legs"] = earlier.get("legs", 1)
        model = cls.load(policy_path(Path(resume), algo, seed), env=env, device="cpu")
        model.set_random_seed(seed + 10_000 * before["legs"])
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
        "control_steps": before["control_steps"] + counter.total,
        "wall_s": before["wall_s"] + wall,
        "legs": before["legs"] + 1,
        "resumed_from": resume,
        "policy": str(path),
    }


def evaluate_saved(
    algo: str, path: str, hold: int, starts: int, start_seed: int, robot_games: int
) -> dict[str, Any]:
    """A saved policy's figures (:func:`learning.experiments.policy_eval.evaluate`), greedy.

    ``decisions`` among them: the decisions it was trained on (whole rollouts, so a little
    over the budget).
    """
    import torch

    sb3 = require_sb3()
    torch.set_num_threads(1)
    model = {"ppo": sb3.PPO, "sac": sb3.SAC}[algo].load(path, device="cpu")

    def make_predict(_env):
        return lambda obs: model.predict(obs, deterministic=True)[0]

    return {"decisions": int(model.num_timesteps)} | policy_eval.evaluate(
        make_predict,
        {**policy_eval.DEEP_ENV, "hold": hold},
        starts=starts,
        start_seed=start_seed,
        robot_games=robot_games,
        robot_seed=start_seed,
    )


def run_seed(args: dict[str, Any], seed: int, position: int) -> dict[str, Any]:
    """Train (unless evaluating only) and evaluate one seed; write ``ALGO-seedS.json``."""
    out = Path(args["out"])
    record_path = out / f"{args['algo']}-seed{seed}.json"
    if args["evaluate_only"]:
        record = json.loads(record_path.read_text())
    else:
        record = train_one(
            args["algo"], seed, args["steps"], args["hold"], args["out"], position, args["resume"]
        )
    evaluation = evaluate_saved(
        args["algo"],
        record["policy"],
        record["hold"],
        args["starts"],
        args["start_seed"],
        args["robot_games"],
    )
    record["decisions"] = evaluation.pop("decisions")
    record["evaluation"] = evaluation
    atomic.write_json(record_path, record)
    return record


def build_parser() -> argparse.ArgumentParser:
    parser = script_parser(__doc__)
    parser.add_argument("--algo", choices=ALGOS, default="ppo", help="SB3 algorithm (defaults)")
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
        "--jobs",
        type=positive_int,
        default=1,
        help="seeds trained at once (processes, one torch thread each)",
    )
    parser.add_argument(
        "--starts", type=positive_int, default=20, help="training-region starts of the evaluation"
    )
    parser.add_argument(
        "--start-seed",
        type=int,
        default=100,
        help="seed of the evaluation's starts and robot games",
    )
    parser.add_argument(
        "--robot-games",
        type=non_negative_int,
        default=3,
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
        "--evaluate-only",
        action="store_true",
        help="evaluate the policies saved in --out, without training",
    )
    return parser


def report(records: list[dict[str, Any]], ne: dict[str, Any]) -> list[str]:
    """The per-seed and mean lines the script prints."""
    lines = [
        "seed  test payoff (outcome)   region mean (reached)   robots mean (gap)   "
        "decisions   control steps   wall [s]"
    ]
    for r in records:
        e = r["evaluation"]
        rob = e.get("robots")
        robots = f"{rob['mean']:.3f} ({rob['gap']:+.3f})" if rob else "-"
        lines.append(
            f"{r['seed']:<5} {e['test']['payoff']:.3f} ({e['test']['outcome']:<8})"
            f"      {e['region']['mean']:.3f} ({e['region']['reached']:>2})"
            f"              {robots:<19} {r['decisions']:>9,}   {r['control_steps']:>13,}"
            f"   {r['wall_s']:8.0f}"
        )
    n = len(records)
    summ = policy_eval.summarise
    tests = summ([r["evaluation"]["test"]["payoff"] for r in records])
    region = [r["evaluation"]["region"]["mean"] for r in records]
    ratio = sum(region) / n / ne["region"]["mean"]
    lines.append(f"mean over {n} seeds (95 % t interval):")
    lines.append(f"  test payoff vs optimal : {tests}   (NE invader {ne['test']['payoff']:.3f})")
    lines.append(
        f"  region starts mean     : {summ(region)}   (NE invader {ne['region']['mean']:.3f}"
        f" from the same starts; ratio {ratio:.3f})"
    )
    if all("robots" in r["evaluation"] for r in records):
        rob = summ([r["evaluation"]["robots"]["mean"] for r in records])
        gap = summ([r["evaluation"]["robots"]["gap"] for r in records])
        lines.append(
            f"  robots payoff          : {rob}   (NE invader {ne['robots']['mean']:.3f},"
            " the same games)"
        )
        lines.append(f"  robots minus model     : {gap}   (NE invader {ne['robots']['gap']:+.3f})")
    lines.append(f"  control steps          : {summ([r['control_steps'] for r in records], 0)}")
    lines.append(f"  wall [s] per policy    : {summ([r['wall_s'] for r in records], 0)}")
    return lines


def main(argv: list[str] | None = None) -> None:
    parser = build_parser()
    args = parser.parse_args(argv)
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
        starts=args.starts,
        start_seed=args.start_seed,
        robot_games=args.robot_games,
        robot_seed=args.start_seed,
    )
    lines = report(records, ne)
    atomic.write_json(args.out / f"{args.algo}-summary.json", {"runs": records, "ne": ne})
    if args.evaluate_only:
        trained = f"the policies saved in {args.out}"
    else:
        more = f" more from {args.resume}" if args.resume else ""
        trained = f"hold {args.hold}, a budget of {args.steps:,} decisions a policy{more}"
    print(
        f"{args.algo.upper()} (SB3 defaults), {trained}; evaluation: test start, "
        f"{args.starts} region starts (seed {args.start_seed}), {args.robot_games} robot games"
    )
    print("\n".join(lines))


if __name__ == "__main__":
    main()
