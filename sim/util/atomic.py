"""Atomic file output (temp file in the target directory, fsync, rename) and its reading back.

A reader (or a resumed session) never sees a half-written file; a crash leaves either the old
file or the new one. :func:`read_npz` reads the project's array files back, refusing a
damaged one with a message that names it.
"""

from __future__ import annotations

import contextlib
import json
import os
import shutil
import tempfile
import zipfile
import zlib
from collections.abc import Iterable, Iterator
from pathlib import Path
from typing import Any

import numpy as np

try:
    import fcntl
except ImportError:  # pragma: no cover - not POSIX
    fcntl = None


def _file_mode() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return 0o666 & ~mask


_FILE_MODE = _file_mode()
"""Mode of a newly written file: what ``open`` would give under this process's umask."""


@contextlib.contextmanager
def atomic_path(path: str | os.PathLike[str], suffix: str = "") -> Iterator[Path]:
    """Yield a temporary path beside ``path``; on success fsync it and rename it onto ``path``.

    ``suffix`` keeps libraries that choose a format by extension (``savefig``, ``savez``) happy.
    On an exception the temporary file is removed and ``path`` is untouched.
    """
    target = Path(path)
    target.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp_name = tempfile.mkstemp(
        prefix=f".{target.name}.", suffix=suffix or target.suffix, dir=target.parent
    )
    os.close(fd)
    tmp = Path(tmp_name)
    os.chmod(tmp, _FILE_MODE)  # mkstemp makes 0600; results are for sharing
    try:
        yield tmp
        with open(tmp, "rb+") as fh:
            os.fsync(fh.fileno())
        os.replace(tmp, target)
        _fsync_dir(target.parent)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


def remove_temp_files(directory: Path, names: Iterable[str] | None = None) -> list[Path]:
    """Delete the temp files interrupted :func:`atomic_path` writes left in ``directory``.

    ``names``: only those of writes to these file names; ``None``: every ``.NAME.*`` file.
    Returns the files removed.
    """
    patterns = [".*.*"] if names is None else [f".{name}.*" for name in names]
    removed = []
    for pattern in patterns:
        for tmp in directory.glob(pattern):
            if tmp.is_file():
                tmp.unlink(missing_ok=True)
                removed.append(tmp)
    return removed


@contextlib.contextmanager
def exclusive_dir(directory: Path, what: str) -> Iterator[None]:
    """Hold an advisory lock on ``directory`` itself (no lock file; released if killed).

    A second process that tries to run ``what`` (a session, a study) there gets a
    :class:`sim.core.config.ConfigError` instead of writing alongside the first.
    """
    from sim.util.validate import ConfigError

    if fcntl is None:  # pragma: no cover - not POSIX: no protection
        yield
        return
    fd = os.open(directory, os.O_RDONLY)
    try:
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            raise ConfigError(
                f"--out: another process is running {what} in {directory}; wait for it to end"
            ) from None
        yield
    finally:
        os.close(fd)


def write_bytes(path: str | os.PathLike[str], data: bytes) -> None:
    """Write ``data`` to ``path`` atomically."""
    with atomic_path(path) as tmp:
        tmp.write_bytes(data)


def write_text(path: str | os.PathLike[str], text: str) -> None:
    """Write ``text`` (UTF-8) to ``path`` atomically."""
    write_bytes(path, text.encode("utf-8"))


def json_ready(obj: Any) -> Any:
    """``obj`` with every non-finite float (NaN, inf) as ``None``: standard JSON has no NaN.

    Recurses through dicts, lists and tuples (tuples become lists); numpy scalars and arrays
    become Python numbers and lists.
    """
    if isinstance(obj, dict):
        return {k: json_ready(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [json_ready(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return json_ready(obj.tolist())
    if isinstance(obj, np.generic):
        obj = obj.item()
    if isinstance(obj, float) and not np.isfinite(obj):
        return None
    return obj


def json_text(obj: Any, indent: int | None = 2) -> str:
    """``obj`` as standard JSON (:func:`json_ready`; a strict parser reads it back)."""
    return json.dumps(json_ready(obj), indent=indent, sort_keys=False, allow_nan=False)


def write_json(path: str | os.PathLike[str], obj: Any) -> None:
    """Write ``obj`` as indented, standard JSON to ``path`` atomically (NaN as ``null``)."""
    write_text(path, json_text(obj) + "\n")


def _fsync_dir(directory: Path) -> None:
    # The rename is durable only once the directory entry is on disk.
    try:
        fd = os.open(directory, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


def json_object(text: str, where: str, error: type[Exception] = ValueError) -> dict[str, Any]:
    """``text`` parsed as a JSON object; ``error`` naming ``where`` if it is not one."""
    try:
        value = json.loads(text)
    except json.JSONDecodeError:
        raise error(f"{where}: not valid JSON") from None
    if not isinstance(value, dict):
        raise error(f"{where}: not a JSON object, got {value!r:.40}")
    return value


def read_npz(
    path: str | os.PathLike[str],
    what: str,
    required: Iterable[str],
    error: type[Exception] = ValueError,
) -> dict[str, np.ndarray]:
    """Every array of the ``.npz`` file ``path`` (no pickles), checked to hold ``required``.

    ``what`` names the kind of file in the messages (``"Q-table"``); ``error`` is raised when
    the file is missing, unreadable (truncated, a damaged zip) or lacks a required entry.
    """
    where = f"{what} {Path(path)}"
    if not Path(path).is_file():
        raise error(f"{where}: no such file")
    with open(path, "rb") as fh:
        head = fh.read(4)
    if head != b"PK\x03\x04":  # every .npz is a zip archive (an empty one is no .npz either)
        kind = "it holds JSON or text" if head[:1] in (b"{", b"[") else "not a zip archive"
        raise error(f"{where}: not a {what} .npz file ({kind}); expected a {what} (.npz)")
    try:
        with np.load(path, allow_pickle=False) as data:
            missing = [k for k in required if k not in data.files]
            if missing:
                raise error(f"{where}: missing {', '.join(missing)} (not a {what} file?)")
            return {k: np.array(data[k]) for k in data.files}
    except error:
        raise
    except (OSError, ValueError, EOFError, KeyError, zipfile.BadZipFile, zlib.error) as err:
        raise error(
            f"{where}: unreadable, truncated or corrupt, refused ({type(err).__name__}: {err})"
        ) from None


SUMMARY = "summary.json"
"""The file a command writes last: its presence says the outputs beside it are complete."""


@contextlib.contextmanager
def staged_dir(out: str | os.PathLike[str]) -> Iterator[Path]:
    """A fresh directory beside ``out`` to write a command's outputs into.

    If the block ends without an error its files move into ``out`` (created if need be), each
    by one rename, :data:`SUMMARY` last; otherwise they are removed and ``out`` is as it was:
    a full disk or a crash half-way leaves no half-written set of files.
    """
    from sim.util.validate import ConfigError

    out = Path(out)
    if out.exists() and not out.is_dir():
        raise ConfigError(f"--out: {out} exists and is not a directory")
    try:
        out.parent.mkdir(parents=True, exist_ok=True)
        stage = Path(tempfile.mkdtemp(prefix=f".{out.name}.", suffix=".staged", dir=out.parent))
    except OSError as err:  # named as the user named it, not by the temporary name
        raise OSError(err.errno, err.strerror, str(out)) from None
    try:
        yield stage
        out.mkdir(exist_ok=True)
        names = sorted(p.name for p in stage.iterdir())
        for name in sorted(names, key=lambda n: n == SUMMARY):
            os.replace(stage / name, out / name)
        _fsync_dir(out)
    finally:
        shutil.rmtree(stage, ignore_errors=True)
