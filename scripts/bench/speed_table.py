"""The speed table of docs/speed.md, measured now: every benchmark script run in this one process.

Each row comes from a benchmark's own ``run()`` (``bench/kinematic.py``, ``bench/team.py``,
``bench/fql.py``, ``bench/simple_loop.py``, ``bench/physics.py``, ``bench/team_physics.py``,
``bench/league.py``, ``bench/vector.py``)
and, for whole commands,
from ``bench/profile_commands.py`` (median of ``--repeats`` processes); then how busy the training
keeps both cores, and ``territory reproduce --quick`` as one process (``--full``: the whole
reproduction too, what ``make run`` runs after its install). Every figure is printed
beside its baseline and its target; measured times and rates are marked ``~`` (they drift with
the machine: run it on a quiet one). ``--markdown`` prints the table as docs/speed.md holds it
(``scripts/dev/check_docs.py --tables --write`` pastes it there).

    python scripts/bench/speed_table.py [--seconds 2] [--repeats 3] [--markdown] [--full]
"""

from __future__ import annotations

import argparse
import importlib.util
import json
import os
import statistics
import sys
import tempfile
from pathlib import Path

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

from learning.cli.common import number_in, positive_int, script_parser, timed

SCRIPTS = Path(__file__).resolve().parents[1]


def _script(name: str):
    """A script of scripts/ (``bench/kinematic``) as a module."""
    module_name = "_speed_" + name.replace("/", "_")
    spec = importlib.util.spec_from_file_location(module_name, SCRIPTS / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module
    spec.loader.exec_module(module)
    return module


def _met(ok: bool) -> str:
    return "met" if ok else "**not met**"


def rows(seconds: float, repeats: int) -> list[tuple[str, str, str]]:
    """``(what, measured, target)`` of every row."""
    out = []
    k = _script("bench/kinematic").run(seconds)
    out.append((
        "compiled whole-game loop vs the plain Python runner (`bench/kinematic.py`)",
        f"{timed(k['ratio'], 0, 1)} x ({timed(k['compiled_steps_per_s'] / 1e6, 0, 2)} M vs "
        f"{timed(k['plain_python_steps_per_s'] / 1e3, 0, 1)} k steps/s)",
        "-",
    ))  # fmt: skip
    t = _script("bench/team").speed(seconds, _script("bench/team").GameConfig())
    out.append((
        "compiled 2v2 team loop: invader steps/s against the 1v1 loop's steps/s (`bench/team.py`)",
        f"{timed(100 * t['ratio_per_invader'], 0, 1)} % (per control step "
        f"{timed(100 * t['ratio_per_step'], 0, 1)} %)",
        f">= 40 %: {_met(t['ratio_per_invader'] >= 0.4)}",
    ))  # fmt: skip
    f = _script("bench/fql").run(seconds=seconds, study=False)
    ac = f["learner_steps_per_s"]
    out.append((
        "compiled FQL learning loop vs plain Python (`bench/fql.py`)",
        f"{timed(f['ratio'], 0, 1)} x ({timed(f['compiled_steps_per_s'] / 1e6, 0, 2)} M vs "
        f"{timed(f['plain_python_steps_per_s'] / 1e3, 0, 1)} k steps/s)",
        f">= 500 x: {_met(f['ratio'] >= 500)}",
    ))  # fmt: skip
    if "facl" in ac and "paper" in ac:
        cost = ac["paper"] / ac["facl"]
        out.append((
            "actor-critic loop: time per control step against the paper FQL's (`bench/fql.py`)",
            f"{timed(cost, 0, 2)} x ({timed(ac['facl'] / 1e6, 0, 1)} M steps/s)",
            f"<= 1.5 x: {_met(cost <= 1.5)}",
        ))  # fmt: skip
    s = _script("bench/simple_loop").run()
    out.append((
        "the paper study, both guards (10 x 400 each), against a straightforward numba loop of "
        "the same rules (`bench/simple_loop.py`)",
        f"{timed(s['ours_s'], 0, 2)} s vs {timed(s['simple_s'], 0, 2)} s "
        f"({timed(s['ratio'], 0, 2)} x)",
        f"no slower: {_met(s['ratio'] <= 1.0)}",
    ))  # fmt: skip
    p = _script("bench/physics").run(games=3)
    out.append((
        "full physics game, one core (`bench/physics.py`): real-time factor; pipeline / bare "
        "stepping",
        f"{timed(p['rtf'], 0, 1)}; {timed(p['ratio'], 0, 3)} x",
        f">= 50: {_met(p['rtf'] >= 50)}; <= 1.25 x: {_met(p['ratio'] <= 1.25)}",
    ))  # fmt: skip
    tp = _script("bench/team_physics").run(rounds=3)
    out.append((
        "team games on the robots, one core (`bench/team_physics.py`): real-time factor of "
        "2v2; 3v3 (1v1 two-player game beside them)",
        f"{timed(tp['2v2']['rtf'], 0, 1)}; {timed(tp['3v3']['rtf'], 0, 1)} "
        f"(1v1 {timed(tp['1v1']['rtf'], 0, 1)})",
        f">= 40: {_met(tp['2v2']['rtf'] >= 40)}; >= 25: {_met(tp['3v3']['rtf'] >= 25)}",
    ))  # fmt: skip
    lg = _script("bench/league").run()
    out.append((
        "kinematic league, 6 x 6 policies on the 200 arena starts, 7,200 games, 2 threads "
        "(`bench/league.py`); against the plain per-step Python loop",
        f"{timed(lg['league_s'], 0, 2)} s ({timed(lg['ratio'], 0, 0)} x)",
        f"< 10 s: {_met(lg['league_s'] < 10.0)}",
    ))  # fmt: skip
    v = _script("bench/vector").run(seconds=seconds, rounds=2, threads=2)
    big = v["rows"][-1]
    vmas = big["vmas_agent_steps_per_s"]
    beside = (
        "" if vmas is None else f" vs {timed(vmas / 1e6, 0, 3)} M ({timed(big['ratio'], 0, 1)} x)"
    )
    batch_1v1 = timed(v["batch_1v1_env_steps_per_s"] / 1e6, 0, 2)
    out.append((
        f"batched 2v2 game, {big['envs']:,} games, random actions, 2 threads, beside VMAS "
        "simple_tag in the same process (`bench/vector.py`)",
        f"{timed(big['agent_steps_per_s'] / 1e6, 0, 2)} M agent-steps/s{beside}",
        f">= 50 x: {_met(big['ratio'] is not None and big['ratio'] >= 50)}; >= 5 M: "
        f"{_met(big['agent_steps_per_s'] >= 5e6)}",
    ))  # fmt: skip
    out.append((
        f"batched 1v1 game ({v['batch_1v1_envs']:,} games) vs the single Gymnasium env stepped "
        "in Python (`bench/vector.py`)",
        f"{timed(v['batch_vs_single'], 0, 0)} x ({batch_1v1} M vs "
        f"{timed(v['single_env_steps_per_s'] / 1e3, 0, 1)} k env-steps/s)",
        f">= 200 x: {_met(v['batch_vs_single'] >= 200)}",
    ))  # fmt: skip
    out.append((
        "the robots' vector env: 2 worker processes against 1 (`bench/vector.py`)",
        f"{timed(v['robots_two_over_one'], 0, 2)} x",
        f">= 1.8 x: {_met(v['robots_two_over_one'] >= 1.8)}",
    ))  # fmt: skip
    out.append(training_cores_row())
    out += command_rows(repeats)
    return out


def training_cores_row() -> tuple[str, str, str]:
    """How busy the kinematic training keeps two cores: CPU time over wall time."""
    import time

    from learning.train.config import TrainingConfig
    from learning.train.run import run_simulations

    config = TrainingConfig(guard="optimal")
    run_simulations(config, range(1), 1)  # load the compiled loop outside the timing
    wall, cpu = time.perf_counter(), time.process_time()
    run_simulations(config, range(config.runs), 2)
    wall, cpu = time.perf_counter() - wall, time.process_time() - cpu
    return (
        "the paper study's simulations vs the optimal guard (10 x 400) on 2 worker threads: "
        "CPU time / wall time",
        f"{timed(cpu / wall, 0, 2)} ({timed(cpu, 0, 2)} s of CPU in {timed(wall, 0, 2)} s)",
        f">= 1.8: {_met(cpu / wall >= 1.8)}",
    )


def reproduce_row(full: bool) -> tuple[str, str, str]:
    """``territory reproduce --quick`` (or, with ``full``, the whole reproduction), one process."""
    pc = _script("bench/profile_commands")
    with tempfile.TemporaryDirectory(prefix="territory-speed-") as tmp:
        argv = [pc.PYTHON, "-m", "learning.cli", "reproduce", "--out", str(Path(tmp) / "r")]
        wall, _ = pc.run_once(argv if full else [*argv, "--quick"])
    if full:
        return (
            "`territory reproduce` (what `make run` runs after the install), whole process",
            f"{timed(wall, 0, 0)} s",
            f"<= 180 s: {_met(wall <= 180)}",
        )
    return (
        "`territory reproduce --quick`, whole process",
        f"{timed(wall, 0, 1)} s",
        f"<= 30 s: {_met(wall <= 30)}",
    )


def command_rows(repeats: int) -> list[tuple[str, str, str]]:
    """Whole commands, each the median of ``repeats`` processes (``bench/profile_commands.py``)."""
    pc = _script("bench/profile_commands")
    with tempfile.TemporaryDirectory(prefix="territory-speed-") as tmp:
        work = Path(tmp)
        table = pc.quick_table(work)
        count = iter(range(10**6))

        def wall(name: str) -> tuple[float, Path]:
            command = next(c for c in pc.COMMANDS if c.name == name)
            outs = [work / f"out-{next(count)}" for _ in range(repeats)]
            runs = [pc.run_once(pc.command_argv(command, table, out))[0] for out in outs]
            return statistics.median(runs), outs[0]

        play, _ = wall("play")
        play_json, _ = wall("play-json")
        physics, evaluation = wall("evaluate-physics-10")
        game_time = sum(json.loads((evaluation / "summary.json").read_text())["durations_s"])
        train = wall("train-optimal")[0] + wall("train-irrational")[0]
    return [
        (
            "`territory play` (one kinematic game, its plot and files), whole process",
            f"{timed(play, 0, 2)} s",
            f"<= 1.0 s: {_met(play <= 1.0)}",
        ),
        (
            "`territory play --json --no-plot`, whole process",
            f"{timed(play_json, 0, 2)} s",
            f"<= 0.7 s: {_met(play_json <= 0.7)}",
        ),
        (
            "`territory evaluate --backend physics --games 10`, whole process: wall; real-time "
            "factor",
            f"{timed(physics, 0, 2)} s for {game_time:.2f} s of games; "
            f"{timed(game_time / physics, 0, 1)} x",
            f">= 60 x: {_met(game_time / physics >= 60)}",
        ),
        (
            "`territory train`, both guards (10 x 400 each), two whole processes",
            f"{timed(train, 0, 2)} s",
            f"<= 5 s: {_met(train <= 5.0)}",
        ),
    ]


def build_parser() -> argparse.ArgumentParser:
    parser = script_parser(__doc__)
    parser.add_argument(
        "--seconds",
        type=number_in(0.1, 60.0),
        default=2.0,
        help="time budget of each in-process timing [s]",
    )
    parser.add_argument(
        "--repeats", type=positive_int, default=3, help="processes per whole command (median)"
    )
    parser.add_argument(
        "--markdown", action="store_true", help="print the Markdown table docs/speed.md holds"
    )
    parser.add_argument(
        "--full",
        action="store_true",
        help="also time the whole reproduction (about 13 minutes here)",
    )
    return parser


def main(argv: list[str] | None = None) -> None:
    args = build_parser().parse_args(argv)
    table = rows(args.seconds, args.repeats)
    table.append(reproduce_row(full=False))
    if args.full:
        table.append(reproduce_row(full=True))
    if args.markdown:
        print("| what | measured | target |\n| --- | --- | --- |")
        for what, measured, target in table:
            print(f"| {what} | {measured} | {target} |")
        return
    for what, measured, target in table:
        print(f"{what}\n    {measured}   (target {target})")


if __name__ == "__main__":
    main()
