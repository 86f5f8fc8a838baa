"""One-file checkpoints with an integrity check: a JSON state plus named float arrays.

A checkpoint is an ``.npz`` holding ``state`` (a JSON string), the arrays, and ``sha256``: a
digest over the state text and every array's name, dtype, shape and bytes. It is written
atomically (temp file, fsync, rename; :mod:`sim.util.atomic`), so a crash leaves the old checkpoint
or the new one, never a mixture. On load a truncated or damaged file, or one whose digest does
not match, is refused with :class:`CheckpointError`; it is never used silently.
"""

from __future__ import annotations

import hashlib
import json
import os
from pathlib import Path
from typing import Any

import numpy as np

from sim.util import atomic
from sim.util.validate import ConfigError

_STATE = "state"
_DIGEST = "sha256"


class CheckpointError(ConfigError):
    """A checkpoint is missing, truncated, corrupt or of another kind."""


def payload_digest(state_text: str, arrays: dict[str, np.ndarray]) -> str:
    """sha256 (hex) over the state text and each array's name, dtype, shape and bytes."""
    h = hashlib.sha256()
    h.update(state_text.encode("utf-8"))
    for name in sorted(arrays):
        a = np.ascontiguousarray(arrays[name])
        h.update(f"\0{name}\0{a.dtype.str}\0{a.shape}\0".encode())
        h.update(a.tobytes())
    return h.hexdigest()


def save_checkpoint(
    path: str | os.PathLike[str], state: dict[str, Any], arrays: dict[str, np.ndarray]
) -> None:
    """Write ``state`` (JSON-ready) and ``arrays`` to ``path`` atomically, with their digest."""
    if _STATE in arrays or _DIGEST in arrays:
        raise ValueError(f"array names {_STATE!r} and {_DIGEST!r} are reserved")
    # Python's float repr round-trips exactly, so the JSON state is bit-exact.
    text = json.dumps(state, sort_keys=True, allow_nan=False)
    arrays = {k: np.ascontiguousarray(v) for k, v in arrays.items()}
    digest = payload_digest(text, arrays)
    with atomic.atomic_path(path, suffix=".npz") as tmp:
        with open(tmp, "wb") as fh:
            np.savez(fh, **arrays, **{_STATE: np.array(text), _DIGEST: np.array(digest)})


def load_checkpoint(path: str | os.PathLike[str]) -> tuple[dict[str, Any], dict[str, np.ndarray]]:
    """Read and verify a checkpoint; return ``(state, arrays)``.

    Raises :class:`CheckpointError` naming the file if it is missing, unreadable (truncated,
    damaged zip), lacks its state or digest, or its digest does not match its contents.
    """
    where = f"checkpoint {Path(path)}"
    arrays = atomic.read_npz(path, "checkpoint", (_STATE, _DIGEST), CheckpointError)
    text = str(arrays.pop(_STATE))
    stored = str(arrays.pop(_DIGEST))
    actual = payload_digest(text, arrays)
    if actual != stored:
        raise CheckpointError(
            f"{where}: integrity check failed (sha256 of the contents {actual[:12]}... does "
            f"not match the stored {stored[:12]}...); the file is corrupt, refused"
        )
    return atomic.json_object(text, f"{where}: state", CheckpointError), arrays


def file_sha256(path: str | os.PathLike[str]) -> str:
    """sha256 (hex) of a file's bytes."""
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for block in iter(lambda: fh.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()
