"""Independent tasks on local worker processes, each result as soon as its task finishes.

PyBullet holds the GIL while it steps, so physics games run in parallel only in processes.
:func:`run_tasks` hands a list of tasks to up to ``workers`` processes (or plays them in this
process when one worker is enough) and yields ``(index, result)`` pairs in the order the tasks
finish. A task's result must not depend on which process ran it or on what ran there before:
every caller gives each task its own seed, so the results are the same whatever the number of
workers.

Start method: ``spawn`` (a fresh interpreter per worker, about 0.8 s of imports each; safe
whatever the parent holds) for long jobs; ``fork`` (``short=True``: the workers inherit the
parent's imported modules and start at once) for a command that lasts a second or two, used
only while the parent runs a single thread (forking a multi-threaded process can copy a lock
held by another thread).

Workers ignore Ctrl-C (the parent handles it and stops them, so the terminal shows one message)
and, on Linux, are killed with the parent (``PR_SET_PDEATHSIG``): a ``kill -9`` of the command
leaves no orphan computing on.
"""

from __future__ import annotations

import ctypes
import multiprocessing
import os
import signal
import sys
import threading
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from typing import Any, TypeVar

T = TypeVar("T")
R = TypeVar("R")

_PR_SET_PDEATHSIG = 1  # from <linux/prctl.h>


def default_workers(tasks: int, workers: int | None = None) -> int:
    """Processes for ``tasks`` tasks: ``workers`` (default: all cores), at most one a task."""
    return max(1, min(workers or os.cpu_count() or 1, tasks))


def run_tasks(
    fn: Callable[[T], R],
    tasks: Sequence[T],
    workers: int | None = None,
    *,
    short: bool = False,
    initializer: Callable[..., None] | None = None,
    initargs: tuple[Any, ...] = (),
    meanwhile: Callable[[], object] | None = None,
) -> Iterator[tuple[int, R]]:
    """Yield ``(i, fn(tasks[i]))`` for every task, in the order the tasks finish.

    ``workers`` processes at most (default: all cores; never more than there are tasks); with
    one, the tasks run here, in order, with no pool. ``fn`` and the tasks must be picklable
    (``fn`` a module-level function). ``initializer(*initargs)`` runs once in each worker (and
    here when no pool is used). An exception in a task is raised here once the other workers
    are stopped; so is an interruption. ``meanwhile()``, if given, runs on a thread of this
    process once the workers have started (e.g. an import the results will need): the
    parent only waits for them.
    """
    n = default_workers(len(tasks), workers)
    if not tasks:
        return
    if n == 1:
        if initializer is not None:
            initializer(*initargs)
        for i, task in enumerate(tasks):
            yield i, fn(task)
        return
    method = "fork" if short and _fork_is_safe() else "spawn"
    pool = ProcessPoolExecutor(
        max_workers=n,
        mp_context=multiprocessing.get_context(method),
        initializer=_start_worker,
        initargs=(os.getpid(), initializer, initargs),
    )
    pending: set = set()
    try:
        index = {pool.submit(fn, task): i for i, task in enumerate(tasks)}
        pending = set(index)
        if meanwhile is not None:
            threading.Thread(target=meanwhile, daemon=True).start()
        while pending:
            finished, pending = wait(pending, return_when=FIRST_COMPLETED)
            for future in finished:
                yield index[future], future.result()
    finally:
        if pending:  # an error or an interruption: the running tasks are lost, stop them now
            for process in list(getattr(pool, "_processes", {}).values()):
                process.terminate()
        pool.shutdown(wait=True, cancel_futures=True)


def _fork_is_safe() -> bool:
    return (
        "fork" in multiprocessing.get_all_start_methods()
        and sys.platform.startswith("linux")
        and threading.active_count() == 1
    )


def _start_worker(
    parent: int, initializer: Callable[..., None] | None, initargs: tuple[Any, ...]
) -> None:
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    if sys.platform.startswith("linux"):
        try:
            ctypes.CDLL(None, use_errno=True).prctl(_PR_SET_PDEATHSIG, signal.SIGTERM)
        except (OSError, AttributeError):
            pass
        if os.getppid() != parent:  # the parent died before the death signal was set
            os._exit(1)
    if initializer is not None:
        initializer(*initargs)
