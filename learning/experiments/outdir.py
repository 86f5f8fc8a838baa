"""What kind of run a directory holds, by its marker file; no command writes over another's.

Every command writes a marker naming what it made (a training run's ``training.json``, a
session's ``session.json``, ...). :func:`claim` refuses a directory that holds a run of
another kind, so ``territory evaluate --out <a training directory>`` cannot replace the
training run's ``summary.json``.
"""

from __future__ import annotations

from pathlib import Path

from sim.validate import ConfigError

MARKERS = {
    "training.json": "a training run",
    "session.json": "an online session",
    "replicates.json": "replicate sessions",
    "study.json": "a study",
    "report.json": "a reproduction",
    "play.json": "a played game",
    "evaluation.json": "an evaluation",
}
"""Marker file -> the kind of run it marks."""


def claim(out: Path, marker: str) -> None:
    """Refuse ``out`` (a :class:`ConfigError` naming it) if it holds a run of another kind."""
    if marker not in MARKERS:
        raise ValueError(f"marker: must be one of {', '.join(MARKERS)}, got {marker!r}")
    if not out.is_dir():
        if out.exists():
            raise ConfigError(f"--out: {out} exists and is not a directory")
        return
    for name, what in MARKERS.items():
        if name != marker and (out / name).exists():
            raise ConfigError(
                f"--out: {out} holds {what} ({name}); choose another directory for this one"
            )
