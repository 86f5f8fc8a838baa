"""Where independent units of work run: local processes or Ray, behind one interface.

Every command that fans out work (``territory train``, ``online --replicates``, ``study``,
``reproduce``) hands its units to :func:`run_units` and receives each result as its unit
finishes. A unit's result depends only on the unit (each carries its own seed), never on
where or in which order it ran, so every executor and every number of workers gives the
same results.

- ``process``: a local pool of worker processes (:func:`learning.train.pool.run_tasks`: workers
  die with their parent and ignore Ctrl-C);
- ``ray``: one-CPU Ray tasks, on a local Ray instance started for the command or on the
  cluster at ``address``; at most ``workers`` run at once (default: the cluster's CPUs);
- ``inline``: one after the other in this process (tests, debugging).

The functions and units cross into other processes, so they must be picklable (a function
defined at module level). On a Ray cluster the units run on other machines: the package must
be installed there, and a unit that writes files (an online session) needs ``--out`` on a file
system every node shares.
"""

from __future__ import annotations

import contextlib
import logging
import os
from collections.abc import Callable, Iterator, Sequence
from typing import Any, TypeVar

from learning.train.pool import run_tasks
from sim.util.validate import ConfigError, check_choice

T = TypeVar("T")
R = TypeVar("R")

EXECUTORS = ("process", "ray", "inline")
"""Where units run (the command line offers ``process`` and ``ray``)."""
CLUSTER_EXTRA = "pip install .[cluster]"
"""What installs Ray."""


class ExecutorError(RuntimeError):
    """A worker process or a Ray node was lost while it ran a unit."""


def check_executor(executor: str, address: str | None = None) -> None:
    """Raise :class:`ConfigError` now, before anything runs, if ``executor`` cannot be used."""
    check_choice("executor", executor, EXECUTORS)
    if address is not None and executor != "ray":
        raise ConfigError("address: only with the ray executor")
    if executor == "ray":
        import_ray()


def import_ray() -> Any:
    """The ``ray`` module, or a :class:`ConfigError` saying how to install it."""
    try:
        import ray
    except ImportError:
        raise ConfigError(f"executor ray: Ray is not installed; {CLUSTER_EXTRA}") from None
    return ray


@contextlib.contextmanager
def executor_session(
    executor: str, workers: int | None = None, address: str | None = None
) -> Iterator[None]:
    """Connect to Ray for the duration, if ``executor`` is ``ray`` and not connected yet.

    Connects to the cluster at ``address`` or starts a local instance of ``workers`` CPUs
    (default: all cores); disconnects at the end (which also stops a local instance).
    """
    ray = import_ray() if executor == "ray" else None
    if ray is None or ray.is_initialized():
        yield
        return
    options: dict[str, Any] = {"logging_level": logging.WARNING, "log_to_driver": False}
    if address is None:
        options.update(num_cpus=workers or os.cpu_count() or 1, include_dashboard=False)
    else:
        options["address"] = address
    try:
        ray.init(**options)
    except (ConnectionError, RuntimeError, ValueError) as err:
        if address is None:
            raise ConfigError(f"executor ray: cannot start a local Ray instance ({err})") from None
        raise ConfigError(
            f"address: cannot connect to the Ray cluster at {address} ({err})"
        ) from None
    try:
        yield
    finally:
        ray.shutdown()


def run_units(
    fn: Callable[[T], R],
    units: Sequence[T],
    executor: str = "process",
    workers: int | None = None,
    *,
    lost: str = "",
    **process_options: Any,
) -> Iterator[tuple[int, R]]:
    """Yield ``(i, fn(units[i]))`` for every unit, in the order the units finish.

    ``process_options`` go to :func:`learning.train.pool.run_tasks` (``short``, ``initializer``,
    ``initargs``, ``meanwhile``) on the process executor. A lost worker or node raises
    :class:`ExecutorError`, its message ending in ``lost`` (what is kept, how to resume). On
    ``ray``, call inside :func:`executor_session`.
    """
    check_choice("executor", executor, EXECUTORS)
    if not units:
        return
    if executor == "inline":
        for i, unit in enumerate(units):
            yield i, fn(unit)
    elif executor == "process":
        from concurrent.futures.process import BrokenProcessPool

        try:
            yield from run_tasks(fn, units, workers, **process_options)
        except BrokenProcessPool as err:
            raise ExecutorError(f"a worker process died ({err}){lost}") from None
    else:
        yield from _ray_units(fn, units, workers, lost)


def _ray_units(
    fn: Callable[[T], R], units: Sequence[T], workers: int | None, lost: str
) -> Iterator[tuple[int, R]]:
    ray = import_ray()
    limit = workers or max(1, int(ray.cluster_resources().get("CPU", 1)))
    remote = ray.remote(num_cpus=1)(fn)
    queue = list(reversed(range(len(units))))
    pending: dict[Any, int] = {}
    try:
        while queue or pending:
            while queue and len(pending) < limit:
                i = queue.pop()
                pending[remote.remote(units[i])] = i
            finished, _ = ray.wait(list(pending), num_returns=1)
            for ref in finished:
                i = pending.pop(ref)
                try:
                    result = ray.get(ref)
                except ray.exceptions.RayError as err:  # a lost worker or node
                    text = str(err).strip()
                    first = text.splitlines()[0] if text else ""
                    raise ExecutorError(
                        f"Ray lost a unit ({type(err).__name__}: {first}){lost}"
                    ) from None
                yield i, result
    finally:
        for ref in pending:  # interrupted or failed: the running units are lost anyway
            with contextlib.suppress(Exception):
                ray.cancel(ref, force=True)
