"""Run the examples of README.md and docs/*.md and compare what they print with what the docs say.

An example is a fenced block with an HTML comment just before it, ``<!-- example: KIND -->``:
``quick`` examples run in the test suite (tests/scripts/test_docs.py), ``long`` ones only here,
before a release; ``synopsis`` blocks (a command's usage) are checked to name only options the
command has; ``file NAME`` writes the block to NAME for the examples after it. With ``output``
(``<!-- example: quick output -->``) the next fenced block is what the example prints; a
``...`` in it matches any text (a whole ``...`` line: any lines); with ``error`` the example
must be refused (exit code 2) and its stderr is compared. A generated table sits
between ``<!-- generated: COMMAND -->`` and ``<!-- end generated -->``; COMMAND prints it
(its measured times, marked ``~``, may differ from run to run; every other figure must not).

    python scripts/dev/check_docs.py [--kind long] [--tables] [--write] [--list]

Shell examples run with bash in a fresh directory holding links to the repository's
``.venv`` and ``scripts`` (so ``.venv/bin/territory`` and ``python scripts/...`` work as
written, and ``runs/`` is written there), the virtual environment first on ``PATH``; with
``root`` (``make run``) in the repository itself.
"""

from __future__ import annotations

import argparse
import os
import re
import shlex
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
DOCS = (ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md")))
KINDS = ("quick", "long", "synopsis", "file")
MARKER = re.compile(r"^<!-- example: (\w+)(.*?) ?-->\s*$")
GENERATED = re.compile(r"^<!-- generated: (.+?) -->\s*$")
END_GENERATED = "<!-- end generated -->"
FENCE = re.compile(r"^```(\w*)\s*$")
TIMEOUT = 3600.0
"""Longest an example may run [s]."""


@dataclass
class Example:
    """One marked fenced block of a Markdown file."""

    path: Path
    line: int
    """The line of its opening fence (1-based)."""
    kind: str
    lang: str
    code: str
    name: str = ""
    """``file`` examples: the file written."""
    expected: str | None = None
    """What it prints, when the docs show it."""
    options: set[str] = field(default_factory=set)

    @property
    def where(self) -> str:
        return f"{self.path.relative_to(ROOT)}:{self.line}"


@dataclass
class Generated:
    """A generated block: the command that prints it and the text the docs hold now."""

    path: Path
    line: int
    command: str
    text: str


def _fence(lines: list[str], i: int, where: str) -> tuple[str, str, int]:
    """The fenced block opening at ``lines[i]``: ``(lang, code, index after its close)``."""
    m = FENCE.match(lines[i]) if i < len(lines) else None
    if not m:
        raise ValueError(f"{where}: an example marker must be followed by a fenced block")
    j = i + 1
    while j < len(lines) and not lines[j].startswith("```"):
        j += 1
    if j == len(lines):
        raise ValueError(f"{where}: the fenced block is not closed")
    return m.group(1), "\n".join(lines[i + 1 : j]) + "\n", j + 1


def parse(path: Path) -> tuple[list[Example], list[Generated]]:
    """The marked examples and generated blocks of the Markdown file ``path``, in order."""
    lines = path.read_text().split("\n")
    examples: list[Example] = []
    generated: list[Generated] = []
    i = 0
    while i < len(lines):
        where = f"{path}:{i + 1}"
        m = MARKER.match(lines[i])
        g = GENERATED.match(lines[i])
        if m:
            kind, words = m.group(1), m.group(2).split()
            if kind not in KINDS:
                raise ValueError(f"{where}: example kind {kind!r} is not one of {KINDS}")
            name = words.pop(0) if kind == "file" and words else ""
            opening = i + 2  # the fence's line, 1-based
            lang, code, i = _fence(lines, i + 1, where)
            example = Example(path, opening, kind, lang, code, name, options=set(words))
            if "output" in words:
                while i < len(lines) and not lines[i].strip():
                    i += 1
                _, example.expected, i = _fence(lines, i, f"{where} (its output)")
            examples.append(example)
            continue
        if g:
            j = i + 1
            while j < len(lines) and lines[j].strip() != END_GENERATED:
                j += 1
            if j == len(lines):
                raise ValueError(f"{where}: no {END_GENERATED} after it")
            text = "\n".join(lines[i + 1 : j]).strip("\n")
            generated.append(Generated(path, i + 1, g.group(1), text))
            i = j + 1
            continue
        i += 1
    return examples, generated


def collect(paths=DOCS) -> tuple[list[Example], list[Generated]]:
    """Every marked example and generated block of ``paths``."""
    examples, generated = [], []
    for path in paths:
        e, g = parse(Path(path))
        examples += e
        generated += g
    return examples, generated


def matches(expected: str, actual: str) -> bool:
    """Whether ``actual`` is ``expected``, ``...`` matching any text (a ``...`` line, any lines).

    Trailing spaces and blank lines at either end are ignored.
    """
    parts = []
    for line in expected.strip("\n").split("\n"):
        if line.strip() == "...":
            parts.append(r"(?:[^\n]*\n)*?")
        else:
            parts.append(re.escape(line.rstrip()).replace(r"\.\.\.", r"[^\n]*?") + r"\n")
    text = "\n".join(line.rstrip() for line in actual.strip("\n").split("\n")) + "\n"
    return re.fullmatch("".join(parts), text) is not None


def workdir() -> Path:
    """A fresh directory with links to the repository's ``.venv`` and ``scripts``."""
    d = Path(tempfile.mkdtemp(prefix="territory-docs-"))
    for name in (".venv", "scripts"):
        (d / name).symlink_to(ROOT / name)
    return d


def environment() -> dict[str, str]:
    env = dict(os.environ)
    env["PATH"] = f"{ROOT / '.venv' / 'bin'}{os.pathsep}{env.get('PATH', '')}"
    env.pop("DISPLAY", None)
    env.pop("WAYLAND_DISPLAY", None)
    return env


def run_example(example: Example, cwd: Path, timeout: float = TIMEOUT) -> tuple[bool, str]:
    """Run ``example`` in ``cwd``; ``(passed, what it printed or why it failed)``.

    A ``file`` example writes its file; a ``synopsis`` checks its options exist.
    """
    if example.kind == "file":
        (cwd / example.name).write_text(example.code)
        return True, ""
    if example.kind == "synopsis":
        extra = [o.split("=", 1)[1] for o in example.options if o.startswith("commands=")]
        unknown = synopsis_problems(example.code, extra[0].split(",") if extra else ())
        return not unknown, "; ".join(unknown)
    if "root" in example.options:  # make run, make test: in the repository itself
        cwd = ROOT
    if example.lang == "python":
        argv = [str(ROOT / ".venv" / "bin" / "python"), "-c", example.code]
    elif example.lang in ("sh", "bash", "console"):
        argv = ["bash", "-e", "-o", "pipefail", "-c", example.code]
    else:
        return False, f"cannot run a {example.lang or 'plain'} block"
    start = time.perf_counter()
    try:
        done = subprocess.run(
            argv, cwd=cwd, env=environment(), capture_output=True, text=True, timeout=timeout
        )
    except subprocess.TimeoutExpired:
        return False, f"timed out after {timeout:.0f} s"
    wall = time.perf_counter() - start
    if "error" in example.options:  # a refusal: exit code 2, its one line on stderr compared
        if done.returncode != 2:
            return False, f"exit code {done.returncode}, expected 2 (a refusal)"
        printed = done.stderr
    elif done.returncode != 0:
        return False, f"exit code {done.returncode}: {done.stderr.strip()[-2000:]}"
    else:
        printed = done.stdout
    if example.expected is not None and not matches(example.expected, printed):
        return False, f"printed (in {wall:.0f} s):\n{printed}"
    return True, printed


def synopsis_problems(code: str, commands=()) -> list[str]:
    """Options a usage block names that its commands do not have, one line each.

    The commands are every ``territory SUB`` or ``scripts/NAME.py`` the block names, and the
    subcommands ``commands`` (``<!-- example: synopsis commands=train,online -->``); an option
    counts as known if one of them has it.
    """
    sys.path.insert(0, str(ROOT))
    from learning.cli import build_parser

    root = build_parser()
    known: set[str] = set()
    named = []
    for sub in [*re.findall(r"territory (\w+)", code), *commands]:
        if sub in root.commands:
            named.append(f"territory {sub}")
            known |= set(root.commands[sub]._option_string_actions)
    for script in re.findall(r"scripts/([\w/]+)\.py", code):
        named.append(f"scripts/{script}.py")
        known |= set(_script_parser(script)._option_string_actions)
    if not named:
        return ["names no territory subcommand or script"]
    flags = set(re.findall(r"(?<![\w-])(--[a-z][a-z0-9-]*)", code))
    return [f"{flag}: no such option of {', '.join(named)}" for flag in sorted(flags - known)]


def _script_parser(name: str) -> argparse.ArgumentParser:
    import importlib.util

    module_name = "_docs_" + name.replace("/", "_")
    spec = importlib.util.spec_from_file_location(module_name, ROOT / "scripts" / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module
    spec.loader.exec_module(module)
    return module.build_parser()


def run_generated(block: Generated, timeout: float = TIMEOUT) -> str:
    """What ``block``'s command prints now (run from the repository's root)."""
    done = subprocess.run(
        shlex.split(block.command),
        cwd=ROOT,
        env=environment(),
        capture_output=True,
        text=True,
        timeout=timeout,
        check=True,
    )
    return done.stdout.strip("\n")


_TIMED = re.compile(r"~[0-9][0-9.,]*")


def same_table(expected: str, actual: str) -> bool:
    """Whether two generated blocks agree: exactly, but for their ``~`` timings.

    A measured time or rate (printed ``~283`` by :func:`learning.cli.common.timed`) matches any
    other in its place; every other figure must be the same, spacing aside.
    """

    def mask(text: str) -> list[list[str]]:
        return [_TIMED.sub("~#", line).split() for line in text.strip("\n").split("\n")]

    return mask(expected) == mask(actual)


def paste(block: Generated, text: str) -> None:
    """Replace ``block``'s lines in its file with ``text``."""
    source = block.path.read_text()
    body = f"{block.text}\n" if block.text else ""
    old = f"<!-- generated: {block.command} -->\n{body}{END_GENERATED}"
    new = f"<!-- generated: {block.command} -->\n{text}\n{END_GENERATED}"
    if old not in source:
        raise ValueError(f"{block.path}:{block.line}: the block changed while it was measured")
    block.path.write_text(source.replace(old, new, 1))


def check_examples(kinds: set[str], only: str | None) -> list[str]:
    """Run the examples of ``kinds`` (and every ``file`` block before them); what failed."""
    examples, _ = collect()
    failed = []
    dirs: dict[Path, Path] = {}
    for example in examples:
        if only and only not in example.where:
            continue
        if example.kind not in kinds and example.kind != "file":
            continue
        cwd = dirs.setdefault(example.path, workdir())
        start = time.perf_counter()
        ok, text = run_example(example, cwd)
        wall = time.perf_counter() - start
        if example.kind != "file":
            print(f"{'ok  ' if ok else 'DIFF'} {example.where} ({example.kind}, {wall:.1f} s)")
        if not ok:
            failed.append(f"{example.where}: {text}")
    return failed


def check_tables(write: bool, only: str | None) -> list[str]:
    """Re-run every generated block's command; paste the result (``write``) or compare it."""
    _, blocks = collect()
    differ = []
    for block in blocks:
        where = f"{block.path.relative_to(ROOT)}:{block.line}"
        if only and only not in where:
            continue
        start = time.perf_counter()
        text = run_generated(block)
        wall = time.perf_counter() - start
        exact = text == block.text
        same = exact or same_table(block.text, text)
        verdict = "same" if exact else "same but for its ~timings" if same else "DIFF"
        print(f"{verdict} {where} `{block.command}` ({wall:.1f} s)")
        if write and not exact:
            paste(block, text)
        elif not same:
            differ.append(f"{where}: `{block.command}` now prints\n{text}")
    return differ


def build_parser() -> argparse.ArgumentParser:
    sys.path.insert(0, str(ROOT))
    from learning.cli.common import script_parser

    parser = script_parser(__doc__)
    parser.add_argument(
        "--kind",
        choices=("long", "quick", "synopsis", "all"),
        default="long",
        help="which examples to run (the test suite runs quick and synopsis)",
    )
    parser.add_argument(
        "--tables",
        action="store_true",
        help="re-run the commands of the generated tables instead of the examples",
    )
    parser.add_argument(
        "--write",
        action="store_true",
        help="with --tables: paste what the commands print into the docs",
    )
    parser.add_argument(
        "--only", metavar="TEXT", help="only the blocks whose FILE:LINE contains TEXT"
    )
    parser.add_argument(
        "--list", action="store_true", help="list the marked blocks and run nothing"
    )
    return parser


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    if args.list:
        examples, blocks = collect()
        for e in examples:
            print(f"{e.where}: {e.kind} {e.lang}{' (output compared)' if e.expected else ''}")
        for b in blocks:
            print(f"{b.path.relative_to(ROOT)}:{b.line}: generated by `{b.command}`")
        return 0
    if args.tables:
        problems = check_tables(args.write, args.only)
    else:
        kinds = {"quick", "long", "synopsis"} if args.kind == "all" else {args.kind}
        problems = check_examples(kinds, args.only)
    for p in problems:
        print(f"\n{p}", file=sys.stderr)
    print(f"{len(problems)} differing")
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main())
