"""What the tests share: the command-line runner and the markers.

Markers (``pytest -m "not slow"`` is the quick loop; ``make test`` runs everything):

- ``physics``: builds PyBullet worlds (every test under ``tests/sim/physics/`` and every test
  whose name or parameters say ``physics``);
- ``slow``: takes seconds (whole studies, reproduce, killed-and-resumed batches);
- ``ray``: starts a local Ray.

Hypothesis runs derandomized everywhere (the profile ``repo``), so a laptop and CI try the very
same examples and a failure found on one is found on the other; ``HYPOTHESIS_PROFILE=explore``
draws fresh examples (and more of them) to hunt for new failures.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Sequence

import pytest
from hypothesis import settings

from learning.cli import main

settings.register_profile("repo", derandomize=True, database=None, deadline=None)
settings.register_profile("explore", max_examples=500, database=None, deadline=None)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "repo"))


def pytest_configure(config: pytest.Config) -> None:
    for name, what in (
        ("physics", "builds PyBullet worlds"),
        ("slow", "takes seconds: left out of the quick loop, pytest -m 'not slow'"),
        ("ray", "starts a local Ray"),
    ):
        config.addinivalue_line("markers", f"{name}: {what}")


def pytest_collection_modifyitems(items: list[pytest.Item]) -> None:
    for item in items:
        path = item.path.as_posix()
        if "/tests/sim/physics/" in path or "physics" in item.name:
            item.add_marker(pytest.mark.physics)


@pytest.fixture
def run_cli(capsys: pytest.CaptureFixture[str]) -> Callable[[Sequence[object]], tuple]:
    """``run_cli(args)``: ``territory ARGS`` in this process; ``(exit code, stdout, stderr)``."""

    def run(args: Sequence[object]) -> tuple[int, str, str]:
        try:
            code = main([str(a) for a in args])
        except SystemExit as exit:  # argparse's own refusals
            code = exit.code
        out = capsys.readouterr()
        return code, out.out, out.err

    return run


@pytest.fixture(scope="session")
def local_ray():
    """One local Ray instance of 2 CPUs for every Ray test (the executor reuses it)."""
    import logging

    import ray  # in the test extra: a missing Ray fails the Ray tests, it does not skip them

    ray.init(num_cpus=2, include_dashboard=False, logging_level=logging.WARNING)
    yield ray
    ray.shutdown()


def children(pid: int) -> set[int]:
    """The child processes of ``pid`` (Linux, from /proc)."""
    from pathlib import Path

    found: set[int] = set()
    for task in Path(f"/proc/{pid}/task").iterdir():
        found.update(int(v) for v in (task / "children").read_text().split())
    return found


def alive(pid: int) -> bool:
    """``pid`` runs (a zombie does not count)."""
    from pathlib import Path

    try:
        state = Path(f"/proc/{pid}/stat").read_text().split(")")[-1].split()[0]
    except FileNotFoundError:
        return False
    return state != "Z"


@pytest.fixture
def orphans_after_kill():
    """``orphans_after_kill(argv, cwd)``: run ``argv``, SIGKILL it once it has two worker
    processes, and return the workers still running a few seconds later (Linux only)."""
    import os
    import signal
    import subprocess
    import sys
    import time

    if not sys.platform.startswith("linux"):
        pytest.skip("reads /proc")

    def run(argv: Sequence[str], cwd: object) -> set[int]:
        proc = subprocess.Popen(argv, cwd=cwd)
        workers: set[int] = set()
        try:
            deadline = time.monotonic() + 120.0
            while proc.poll() is None and len(workers) < 2 and time.monotonic() < deadline:
                workers |= children(proc.pid)
                time.sleep(0.05)
            assert proc.poll() is None and len(workers) >= 2, "no two workers to orphan"
            time.sleep(0.5)  # the workers are busy now
            os.kill(proc.pid, signal.SIGKILL)
        finally:
            proc.wait()
        deadline = time.monotonic() + 10.0
        while any(alive(w) for w in workers) and time.monotonic() < deadline:
            time.sleep(0.1)
        return {w for w in workers if alive(w)}

    return run
