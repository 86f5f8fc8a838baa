"""What kind of run a directory holds, by its marker file; no command writes over another's.

Every command writes a marker naming what it made (a training run's ``training.json``, a
session's ``session.json``, ...). :func:`claim` refuses a directory that holds a run of
another kind, so ``territory evaluate --out <a training directory>`` cannot replace the
training run's ``summary.json``.
"""

from __future__ import annotations

from pathlib import Path

from sim.util.validate import ConfigError

TRAINING = "training.json"
"""The marker of a training run (``territory train``)."""
SESSION = "session.json"
"""The marker of an online session (``territory online``)."""
PLAY = "play.json"
"""The marker of a played game (``territory play``)."""
EVALUATION = "evaluation.json"
"""The marker of an evaluation (``territory evaluate``)."""
GUARD_TRAINING = "guard-training.json"
"""The marker of a learning guard's training run (``territory train --learn guard|both``)."""
QTABLE = "qtable.npz"
"""An online session's (or a replayable run's) invader table."""
GUARD_TABLE = "guard.npz"
"""A learning guard's tables (a guard table file, as ``territory train --learn guard`` writes)."""
MARKERS = {
    TRAINING: "a training run",
    SESSION: "an online session",
    # Named here, not imported: these modules import the evaluation, which imports this one.
    "replicates.json": "replicate sessions",
    "report.json": "a reproduction",
    "study.json": "a study",
    "league.json": "a league",
    PLAY: "a played game",
    EVALUATION: "an evaluation",
    GUARD_TRAINING: "a guard training run",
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
