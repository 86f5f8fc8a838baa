"""How the project compiles its hot loops with numba, in one place.

Numba is imported only when compiled code first runs: a command that plays one game in plain
Python (``territory play``, ``--help``, every refusal of bad input) never pays for importing
it or for loading its cached builds. So the project's functions that compiled code calls are
marked with :func:`register_jitable` from here, not numba's: it only records them, and the
first :func:`compiled` function to run registers them all with numba before it compiles.
"""

from __future__ import annotations

import contextlib
import hashlib
import os
import sys
import threading
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any, Generic, TypeVar

F = TypeVar("F", bound=Callable)

_PENDING: list[Callable] = []
"""Functions marked :func:`register_jitable` while numba was not yet in use."""
_ACTIVE = False
"""Whether numba is in use (every marked function registered with it)."""
_LOCK = threading.RLock()
"""Held while numba is brought in and while a build is made: training threads start together."""


def register_jitable(fn: F) -> F:
    """Mark ``fn`` as callable from compiled code (numba's ``register_jitable``, deferred).

    ``fn`` itself is returned unchanged: called from Python it is plain Python.
    """
    with _LOCK:
        if _ACTIVE:
            from numba.extending import register_jitable as register

            register(fn)
        else:
            _PENDING.append(fn)
    return fn


_BLAS_PROBE = "scipy.linalg.cython_blas"
"""What numba imports, as it loads, to learn whether ``np.dot`` can be compiled."""


def activate() -> None:
    """Import numba and register every function marked so far (idempotent)."""
    global _ACTIVE
    with _LOCK:
        if _ACTIVE:
            return
        _import_numba_without_blas()
        from numba.extending import register_jitable as register

        for fn in _PENDING:
            register(fn)
        _PENDING.clear()
        _ACTIVE = True


def _import_numba_without_blas() -> None:
    """Import numba without its probe for BLAS, unless SciPy's linear algebra is loaded already.

    Numba's array module probes for BLAS (for ``np.dot`` and ``np.linalg`` in compiled code)
    by importing ``scipy.linalg``: a third of a second, longer than most of this project's
    commands spend computing, paid by every process that runs compiled code. The project's
    compiled code is scalar loops over preallocated arrays and calls no BLAS routine, so the
    probe is made to fail at once (a ``None`` entry in ``sys.modules`` refuses that one import
    before SciPy is touched) while numba loads; the entry is removed again straight after,
    so SciPy imports normally later in the process. A build that did call ``np.dot`` would
    fail to compile with numba's own "scipy is required" error, not run differently.
    """
    if "numba" in sys.modules or "scipy.linalg" in sys.modules:
        return
    sys.modules[_BLAS_PROBE] = None  # type: ignore[assignment]
    try:
        import numba.np.arraymath  # noqa: F401  (where the probe runs, once per process)
    finally:
        if sys.modules.get(_BLAS_PROBE, 0) is None:
            del sys.modules[_BLAS_PROBE]


class Compiled(Generic[F]):
    """A function compiled in nopython mode on its first call (see :func:`compiled`).

    Calling it calls the build; per-step callers keep :attr:`dispatcher` instead (one Python
    call less a step). :attr:`py_func` is the plain Python function.
    """

    __slots__ = ("_cache_dir", "_dispatcher", "py_func")

    def __init__(self, fn: F) -> None:
        self.py_func = fn
        self._dispatcher: Any = None
        # The cache directory in force where the function is defined (see key_cache_by).
        self._cache_dir = os.environ.get("NUMBA_CACHE_DIR")

    @property
    def dispatcher(self) -> F:
        """The numba build (compiled, or loaded from the disk cache, on first use)."""
        if self._dispatcher is None:
            with _LOCK:
                if self._dispatcher is None:
                    activate()
                    from numba import njit
                    from numba.core import config

                    build = njit(cache=True, nogil=True, _nrt=False)
                    # Numba picks the cache directory as it wraps the function (re-reading
                    # the environment): the one of the packages imported where it was
                    # defined, as an eager build would.
                    with _cache_dir(config, self._cache_dir):
                        self._dispatcher = build(self.py_func)
        return self._dispatcher

    def __call__(self, *args: Any) -> Any:
        return self.dispatcher(*args)


@contextlib.contextmanager
def _cache_dir(config: Any, path: str | None) -> Iterator[None]:
    # NUMBA_CACHE_DIR and numba's config set to ``path`` for a while (unset: numba's default).
    old_env, old_config = os.environ.get("NUMBA_CACHE_DIR"), config.CACHE_DIR
    _set_env("NUMBA_CACHE_DIR", path)
    config.CACHE_DIR = path or ""
    try:
        yield
    finally:
        _set_env("NUMBA_CACHE_DIR", old_env)
        config.CACHE_DIR = old_config


def _set_env(name: str, value: str | None) -> None:
    if value is None:
        os.environ.pop(name, None)
    else:
        os.environ[name] = value


def compiled(fn: F) -> Compiled[F]:
    """Compile a :func:`register_jitable` function in nopython mode, when it first runs.

    ``cache``: the build is kept on disk, so only the first run of a checkout pays for it.
    ``nogil``: threads run independent games on all cores.
    ``_nrt=False``: no reference counting. Numba otherwise increfs and decrefs every array
    and generator handed to a helper; those atomic operations took a third of a control step.
    The price is that compiled code may not allocate: callers pass in a workspace.
    """
    return Compiled(fn)


_AUTO = "TERRITORY_NUMBA_CACHE_AUTO"
"""Set to the cache directory this module chose, so a later call may replace its own choice."""


def key_cache_by(*packages: Path) -> Path | None:
    """Point numba's on-disk cache at a directory keyed by the sources of ``packages``.

    Numba invalidates a cached function only when *its own* file changes; the helpers it
    inlines from other modules can change underneath it and a stale build would run. Keying
    the cache directory by a hash of every module a package's compiled code can inline rules
    that out. Each package keys by itself and what it builds on (``sim`` by ``sim``,
    ``learning`` by ``sim`` and ``learning``); every function is cached under the key in force
    where it is defined (:class:`Compiled` keeps it), that of the packages imported before it.
    A ``NUMBA_CACHE_DIR`` the user set is left alone. Returns the directory chosen.
    """
    user = os.environ.get("NUMBA_CACHE_DIR")
    if user and os.environ.get(_AUTO) != user:
        return None
    digest = hashlib.sha256()
    for package in packages:
        for source in sorted(package.rglob("*.py")):
            digest.update(source.relative_to(package.parent).as_posix().encode())
            digest.update(source.read_bytes())
    base = Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache")
    path = base / "guarding-territory" / "numba" / digest.hexdigest()[:16]
    os.environ["NUMBA_CACHE_DIR"] = os.environ[_AUTO] = str(path)
    # Numba reads the variable when it is imported; if it already is, tell it directly.
    numba_config = sys.modules.get("numba.core.config")
    if numba_config is not None:
        numba_config.CACHE_DIR = str(path)
    return path
