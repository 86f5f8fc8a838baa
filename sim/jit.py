"""How the project compiles its hot loops with numba, in one place."""

from __future__ import annotations

import hashlib
import os
from collections.abc import Callable
from pathlib import Path
from typing import TypeVar

from numba import njit
from numba.core import config as numba_config

F = TypeVar("F", bound=Callable)


def compiled(fn: F) -> F:
    """Compile a ``register_jitable`` function in nopython mode.

    ``cache``: the build is kept on disk, so only the first run of a checkout pays for it.
    ``nogil``: threads run independent games on all cores.
    ``_nrt=False``: no reference counting. Numba otherwise increfs and decrefs every array
    and generator handed to a helper; those atomic operations took a third of a control step.
    The price is that compiled code may not allocate: callers pass in a workspace.
    """
    return njit(cache=True, nogil=True, _nrt=False)(fn)  # type: ignore[return-value]


_AUTO = "TERRITORY_NUMBA_CACHE_AUTO"
"""Set to the cache directory this module chose, so a later call may replace its own choice."""


def key_cache_by(*packages: Path) -> Path | None:
    """Point numba's on-disk cache at a directory keyed by the sources of ``packages``.

    Numba invalidates a cached function only when *its own* file changes; the helpers it
    inlines from other modules can change underneath it and a stale build would run. Keying
    the cache directory by a hash of every module a package's compiled code can inline rules
    that out. Each package keys by itself and what it builds on (``sim`` by ``sim``,
    ``learning`` by ``sim`` and ``learning``); numba reads the directory when a function is
    decorated, so every function is cached under the key of the packages imported before it.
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
    numba_config.CACHE_DIR = str(path)
    return path
