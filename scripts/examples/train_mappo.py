"""Multi-agent deep RL on the team game: BenchMARL's MAPPO trains 2v2 invaders against the
assignment guards (``--task invaders``) or 2v2 guards against the NE invaders (``--task
guards``) through the batched game, and each policy is judged by the league from starts it
never trained on.

Training: the BenchMARL task of :mod:`sim.envs.benchmarl` (arena starts from the training
seed's own games, each decision held ``--hold`` control periods), MAPPO with BenchMARL's
default settings and MLPs (no tuning) but ``--epochs`` passes over each batch, ``--envs``
games stepped at once, ``--frames`` decisions in all, on the CPU with one torch thread per
process and ``--jobs`` seeds at a time. Judging (:mod:`learning.experiments.judge.batch_policy`):
the policy plays greedily (the mean action) from the league's ``test`` start and its ``arena``
and ``contested`` sets (a stream no training draws from) against every analytic strategy of
the other team; its regret to the best analytic team per start is printed beside the analytic
team's own payoff (the pairwise-NE invaders, or the assignment guards ``optimal``). Each run
writes ``OUT/mappo-TASK-seedS.pt`` (the policy's state dict) and ``OUT/mappo-TASK-seedS.json``
(its figures, the wall and CPU seconds of its training); ``OUT/mappo-TASK-summary.json`` holds
them all.

    pip install .[deep,marl]
    python scripts/examples/train_mappo.py --task invaders --seeds 100 101 102
"""

from __future__ import annotations

import argparse
import multiprocessing
import tempfile
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any

import numpy as np

from learning.cli.common import UsageError, positive_int, script_parser
from learning.experiments.judge.batch_policy import league_with
from learning.experiments.judge.league import (
    ANALYTIC_GUARDS,
    ANALYTIC_INVADERS,
    regret,
    start_set,
)
from sim.util import atomic
from sim.util.stats import mean_interval

TASKS = {"invaders": ("INVADERS_2V2", "invader"), "guards": ("GUARDS_2V2", "guard")}
"""``--task``: the BenchMARL task and the side that learns."""
TEAMS = "2v2"
JUDGED_ON = ("test", "arena", "contested")
INSTALL = "pip install .[deep,marl]"


def require_marl() -> None:
    """A one-line :class:`UsageError` with the install when BenchMARL is missing."""
    try:
        import benchmarl  # noqa: F401
    except ImportError:
        raise UsageError(
            f"scripts/examples/train_mappo.py needs the optional dependency benchmarl: {INSTALL}"
        ) from None


def experiment(task: str, seed: int, frames: int, envs: int, epochs: int, hold: int) -> Any:
    """The BenchMARL MAPPO experiment of one seed (nothing written but a scratch folder)."""
    from benchmarl.algorithms import MappoConfig
    from benchmarl.experiment import Experiment, ExperimentConfig
    from benchmarl.models.mlp import MlpConfig

    from sim.envs.benchmarl import GuardingTerritoryTask

    cfg = ExperimentConfig.get_from_yaml()
    cfg.sampling_device = cfg.train_device = cfg.buffer_device = "cpu"
    cfg.max_n_frames = frames
    cfg.on_policy_n_envs_per_worker = envs
    cfg.on_policy_collected_frames_per_batch = min(frames, 50 * envs)
    cfg.on_policy_n_minibatch_iters = epochs
    cfg.evaluation = False
    cfg.loggers = []
    cfg.create_json = False
    cfg.render = False
    cfg.checkpoint_interval = 0
    cfg.checkpoint_at_end = False
    cfg.save_folder = tempfile.mkdtemp(prefix="mappo-")
    name, _ = TASKS[task]
    return Experiment(
        task=getattr(GuardingTerritoryTask, name).get_task(config={"hold": hold}),
        algorithm_config=MappoConfig.get_from_yaml(),
        model_config=MlpConfig.get_from_yaml(),
        critic_model_config=MlpConfig.get_from_yaml(),
        seed=seed,
        config=cfg,
    )


def greedy(policy: Any, group: str) -> Any:
    """The policy's mean action as a function of the batch's observations ``[B, A, D]``."""
    import torch
    from tensordict import TensorDict
    from torchrl.envs.utils import ExplorationType, set_exploration_type

    def act(obs: np.ndarray) -> np.ndarray:
        b, k = obs.shape[:2]
        inner = TensorDict({"observation": torch.from_numpy(obs)}, batch_size=(b, k))
        with torch.no_grad(), set_exploration_type(ExplorationType.DETERMINISTIC):
            out = policy(TensorDict({group: inner}, batch_size=(b,)))
        return out[group, "action"].numpy()

    return act


def judge(act: Any, side: str, hold: int, games: int | None) -> dict[str, Any]:
    """The policy's league figures on every start set, against every analytic opponent."""
    opponents = ANALYTIC_GUARDS if side == "invader" else ANALYTIC_INVADERS
    benchmark = "ne" if side == "invader" else "optimal"
    figures: dict[str, Any] = {}
    for name in JUDGED_ON:
        starts = start_set(name, TEAMS)[:games]
        league = league_with("mappo", side, act, starts, name, hold)
        per: dict[str, Any] = {}
        for o in opponents:
            r = regret(league, side, "mappo", o)
            per[o] = {
                "payoff": r["mean_payoff"],
                "regret": r["to_best_analytic"],
                "benchmark_payoff": float(np.mean(_payoffs(league, side, benchmark, o))),
                "payoffs": [float(x) for x in _payoffs(league, side, "mappo", o)],
            }
        figures[name] = {"starts": len(starts), "opponents": per}
    return figures


def _payoffs(league: Any, side: str, me: str, opponent: str) -> np.ndarray:
    """The payoffs of entrant ``me`` of ``side`` against ``opponent``, per start [units]."""
    inv, grd = (me, opponent) if side == "invader" else (opponent, me)
    return league.payoffs[league.index("invader", inv), league.index("guard", grd)]


def train_one(args: dict[str, Any], seed: int) -> dict[str, Any]:
    """Train and judge one seed (a worker's task); its record is written as it ends."""
    import warnings

    import torch

    # BenchMARL 1.5 builds TorchRL's SyncDataCollector, which TorchRL 0.11 marks deprecated.
    warnings.filterwarnings("ignore", "SyncDataCollector has been deprecated", DeprecationWarning)
    torch.set_num_threads(1)
    task, out = args["task"], Path(args["out"])
    _, side = TASKS[task]
    exp = experiment(task, seed, args["frames"], args["envs"], args["epochs"], args["hold"])
    wall, cpu = time.perf_counter(), time.process_time()
    exp.run()
    wall, cpu = time.perf_counter() - wall, time.process_time() - cpu
    stem = out / f"mappo-{task}-seed{seed}"
    atomic.write_bytes(stem.with_suffix(".pt"), _state_bytes(exp.policy))
    group = "invaders" if side == "invader" else "guards"
    record = {
        "algo": "mappo", "task": task, "seed": seed, "teams": TEAMS, "frames": args["frames"],
        "envs": args["envs"], "epochs": args["epochs"], "hold": args["hold"],
        "wall_s": wall, "cpu_s": cpu,
        "evaluation": judge(greedy(exp.policy, group), side, args["hold"], args["games"]),
    }  # fmt: skip
    atomic.write_json(stem.with_suffix(".json"), record)
    return record


def _state_bytes(policy: Any) -> bytes:
    import io

    import torch

    buffer = io.BytesIO()
    torch.save(policy.state_dict(), buffer)
    return buffer.getvalue()


def report(records: list[dict[str, Any]], side: str) -> list[str]:
    """The per-seed lines and the means over seeds (95 % t intervals) the script prints."""
    opponents = ANALYTIC_GUARDS if side == "invader" else ANALYTIC_INVADERS
    bench = "pairwise-NE invaders" if side == "invader" else "assignment guards (optimal)"
    lines = ["seed  wall [s]  cpu [s]  " + "  ".join(f"{n} regret" for n in JUDGED_ON)]
    for r in records:
        e = r["evaluation"]
        cells = [f"{e[n]['opponents'][opponents[0]]['regret']['mean']:>13.3f}" for n in JUDGED_ON]
        lines.append(f"{r['seed']:<5} {r['wall_s']:>8.0f}  {r['cpu_s']:>7.0f}  " + " ".join(cells))
    lines.append(
        f"mean over {len(records)} seeds (95 % t interval over seeds); beside: the {bench}"
    )
    for name in JUDGED_ON:
        for o in opponents:
            pays = [r["evaluation"][name]["opponents"][o]["payoff"] for r in records]
            regs = [r["evaluation"][name]["opponents"][o]["regret"]["mean"] for r in records]
            ref = records[0]["evaluation"][name]["opponents"][o]["benchmark_payoff"]
            n = records[0]["evaluation"][name]["starts"]
            lines.append(
                f"  {name} ({n}) vs {o:<9}: payoff {_ci(pays)}, regret {_ci(regs)}"
                f"   ({bench} {ref:.3f})"
            )
    lines.append(f"  wall [s] per policy: {_ci([r['wall_s'] for r in records], 0)}")
    return lines


def _ci(values: list[float], digits: int = 3) -> str:
    m = mean_interval(np.asarray(values, dtype=np.float64))
    half = "-" if m["half_width"] is None else f"{m['half_width']:.{digits}f}"
    return f"{m['mean']:.{digits}f} +- {half} (n={len(values)})"


def build_parser() -> argparse.ArgumentParser:
    parser = script_parser(__doc__)
    parser.add_argument("--task", choices=tuple(TASKS), default="invaders", help="who learns")
    parser.add_argument("--seeds", type=int, nargs="+", default=[100, 101, 102],
                        help="training seeds, one policy each")  # fmt: skip
    parser.add_argument("--frames", type=positive_int, default=300_000,
                        help="budget per policy in decisions of every game together")  # fmt: skip
    parser.add_argument("--envs", type=positive_int, default=120, help="games stepped at once")
    parser.add_argument("--epochs", type=positive_int, default=10,
                        help="passes over each batch (BenchMARL's default: 45)")  # fmt: skip
    parser.add_argument("--hold", type=positive_int, default=25,
                        help="control periods (10 ms) each decision is held")  # fmt: skip
    parser.add_argument("--games", type=positive_int, default=None,
                        help="judge on the first N starts of each set (default: all)")  # fmt: skip
    parser.add_argument("--jobs", type=positive_int, default=1, help="seeds trained at once")
    parser.add_argument("--out", type=Path, default=Path("runs/mappo"),
                        help="directory of the policies and their figures")  # fmt: skip
    return parser


def main(argv: list[str] | None = None) -> None:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        require_marl()
    except UsageError as err:
        parser.error(str(err))
    args.out.mkdir(parents=True, exist_ok=True)
    options = vars(args)
    if args.jobs == 1 or len(args.seeds) == 1:
        records = [train_one(options, s) for s in args.seeds]
    else:
        context = multiprocessing.get_context("spawn")
        with ProcessPoolExecutor(min(args.jobs, len(args.seeds)), mp_context=context) as pool:
            records = list(pool.map(train_one, [options] * len(args.seeds), args.seeds))
    side = TASKS[args.task][1]
    atomic.write_json(
        args.out / f"mappo-{args.task}-summary.json",
        {"runs": records},
    )
    print(
        f"MAPPO (BenchMARL defaults, {args.epochs} epochs), {TEAMS} {args.task} learn, "
        f"{args.frames:,} decisions a policy over {args.envs} games, hold {args.hold}; judged "
        f"by the league from {', '.join(JUDGED_ON)} against every analytic opponent"
    )
    print("\n".join(report(records, side)))


if __name__ == "__main__":
    main()
