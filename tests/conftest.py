"""What the tests share: the command-line runner and the markers.

Markers (``pytest -m "not slow"`` is the quick loop; ``make test`` runs everything):

- ``physics``: builds PyBullet worlds (every test under ``tests/sim/physics/`` and every test
  whose name or parameters say ``physics``);
- ``slow``: takes seconds (whole studies, reproduce, killed-and-resumed batches);
- ``ray``: starts a local Ray.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import pytest

from learning.cli import main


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
