"""Where whole commands spend their time: wall and CPU time, imports, and a profile of each.

Runs each command as its own process, as a user types it, ``--repeats`` times, and prints the
median wall time [s], the median CPU time of the process and its children [s], their ratio
(how many cores it kept busy) and the target, beside the bare interpreter's start as the
baseline every command pays. ``--imports`` adds what each command's imports cost (Python's
``-X importtime``, the heaviest top-level packages); ``--profile NAME`` prints the functions
of one command with the most cumulative time (cProfile, the parent process only).

    python scripts/bench/profile_commands.py [--repeats 3] [--only play] [--imports]
                                       [--profile play] [--markdown]

The Q-table the evaluations play is trained first (20 epochs, not timed). Timings are marked
``~``: they drift with the machine (run it on a quiet one).
"""

from __future__ import annotations

import argparse
import os
import re
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

from learning.cli.common import positive_int, print_fenced, script_parser, timed

ROOT = Path(__file__).resolve().parents[2]
PYTHON = sys.executable


@dataclass(frozen=True)
class Command:
    """One command line to time."""

    name: str
    argv: tuple[str, ...]
    """After ``python -m learning.cli``; ``{table}`` and ``{out}`` are filled in."""
    target: str
    """What it should take, in words (``-`` for none)."""


_EVALUATE = ("evaluate", "--qtable", "{table}", "--guard", "optimal", "--out", "{out}")

COMMANDS = (
    Command("play", ("play", "--out", "{out}"), "<= 1.0 s"),
    Command("play-json", ("play", "--out", "{out}", "--json", "--no-plot"), "<= 0.7 s"),
    Command("evaluate-model-1", (*_EVALUATE, "--games", "1"), "-"),
    Command("evaluate-model-10", (*_EVALUATE, "--games", "10"), "-"),
    Command(
        "evaluate-physics-10",
        (*_EVALUATE, "--games", "10", "--backend", "physics"),
        "<= 1.85 s (>= 60x real time)",
    ),
    Command("train-optimal", ("train", "--guard", "optimal", "--out", "{out}"), "-"),
    Command("train-irrational", ("train", "--guard", "irrational", "--out", "{out}"), "-"),
)
"""The commands profiled; the two ``train`` together are the paper's study (target <= 5 s)."""


def _cpu_of_children() -> float:
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    return usage.ru_utime + usage.ru_stime


def run_once(argv: list[str]) -> tuple[float, float]:
    """``(wall [s], CPU [s])`` of one process running ``argv``; it must succeed."""
    cpu0, start = _cpu_of_children(), time.perf_counter()
    done = subprocess.run(argv, capture_output=True, text=True, cwd=ROOT)
    wall, cpu = time.perf_counter() - start, _cpu_of_children() - cpu0
    if done.returncode != 0:
        raise RuntimeError(f"{' '.join(argv)} failed: {done.stderr.strip()[-500:]}")
    return wall, cpu


def command_argv(command: Command, table: Path, out: Path, *python_flags: str) -> list[str]:
    """The process's argv, the output directory fresh (a command refuses to replace a run)."""
    args = [a.format(table=table, out=out) for a in command.argv]
    return [PYTHON, *python_flags, "-m", "learning.cli", *args]


def quick_table(work: Path) -> Path:
    """A Q-table to evaluate: one 20-epoch simulation against the optimal guard."""
    out = work / "table"
    argv = [PYTHON, "-m", "learning.cli", "train", "--guard", "optimal", "--runs", "1"]
    subprocess.run([*argv, "--epochs", "20", "--out", str(out)], check=True, capture_output=True)
    return out / "run-00" / "qtable.npz"


def import_costs(argv: list[str], top: int = 6) -> list[tuple[str, float]]:
    """The ``top`` heaviest top-level imports of a process [s] (``-X importtime``)."""
    done = subprocess.run(
        [argv[0], "-X", "importtime", *argv[1:]], capture_output=True, text=True, cwd=ROOT
    )
    costs: dict[str, float] = {}
    for line in done.stderr.splitlines():
        m = re.match(r"import time:\s+\d+ \|\s+(\d+) \| (\S+)$", line)  # top level: no indent
        if m:
            costs[m[2]] = costs.get(m[2], 0.0) + int(m[1]) / 1e6
    return sorted(costs.items(), key=lambda kv: -kv[1])[:top]


def profile(argv: list[str], rows: int = 25) -> str:
    """cProfile's cumulative-time listing of one run of ``argv`` (the parent process)."""
    with tempfile.NamedTemporaryFile(suffix=".prof") as f:
        subprocess.run(
            [argv[0], "-m", "cProfile", "-o", f.name, *argv[1:]],
            capture_output=True,
            check=True,
            cwd=ROOT,
        )
        import io
        import pstats

        buf = io.StringIO()
        pstats.Stats(f.name, stream=buf).sort_stats("cumulative").print_stats(rows)
        return buf.getvalue()


def measure(args: argparse.Namespace) -> None:
    with tempfile.TemporaryDirectory(prefix="territory-profile-") as tmp:
        work = Path(tmp)
        table = quick_table(work)
        runs = 0

        def fresh() -> Path:
            nonlocal runs
            runs += 1
            return work / f"out-{runs}"

        base = [run_once([PYTHON, "-c", "pass"]) for _ in range(args.repeats)]
        print(f"{'command':<20} {'wall s':>8} {'CPU s':>8} {'CPU/wall':>9}  target")
        print(
            f"{'(python -c pass)':<20} {timed(statistics.median(w for w, _ in base), 8, 3)} "
            f"{timed(statistics.median(c for _, c in base), 8, 3)} {'':>9}  -"
        )
        for command in COMMANDS:
            if args.only and args.only not in command.name:
                continue
            times = [run_once(command_argv(command, table, fresh())) for _ in range(args.repeats)]
            wall = statistics.median(w for w, _ in times)
            cpu = statistics.median(c for _, c in times)
            print(
                f"{command.name:<20} {timed(wall, 8, 3)} {timed(cpu, 8, 3)} "
                f"{timed(cpu / wall, 9, 2)}  {command.target}"
            )
            if args.imports:
                costs = import_costs(command_argv(command, table, fresh()))
                print("    imports: " + ", ".join(f"{n} {timed(s, 0, 3)}" for n, s in costs))
        if args.profile:
            chosen = [c for c in COMMANDS if c.name == args.profile]
            print()
            print(profile(command_argv(chosen[0], table, fresh())))


def build_parser() -> argparse.ArgumentParser:
    parser = script_parser(__doc__)
    parser.add_argument(
        "--repeats", type=positive_int, default=3, help="runs of each command (the median kept)"
    )
    parser.add_argument("--only", metavar="TEXT", help="only the commands whose name has TEXT")
    parser.add_argument(
        "--imports", action="store_true", help="also print each command's heaviest imports"
    )
    parser.add_argument(
        "--profile",
        choices=[c.name for c in COMMANDS],
        help="also print the cProfile listing of one run of this command",
    )
    parser.add_argument("--markdown", action="store_true", help="print the table as a fenced block")
    return parser


def main(argv: list[str] | None = None) -> None:
    args = build_parser().parse_args(argv)
    os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
    print_fenced(measure, args)


if __name__ == "__main__":
    main()
