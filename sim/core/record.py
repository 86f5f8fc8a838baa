"""A played game: per-step times, poses and commands, outcome, payoff and duration."""

from __future__ import annotations

import io
from dataclasses import dataclass

import numpy as np

from sim.core.rules import OUTCOME_NAMES
from sim.util import atomic

TRAJECTORY_COLUMNS = (
    "invader_x",
    "invader_y",
    "invader_phi",
    "guard_x",
    "guard_y",
    "guard_phi",
    "invader_omega",
    "guard_omega",
)
"""Columns of :attr:`GameRecord.trajectory`: poses [units, rad] and commands [rad/s]."""


@dataclass(frozen=True)
class GameRecord:
    """One game.

    Row ``k`` of the trajectory is the state at ``t = k dt`` and the commands applied from
    ``k`` to ``k + 1`` (the last row's commands are NaN: the game is over).
    """

    trajectory: np.ndarray
    """``(steps + 1, 8)`` array in :data:`TRAJECTORY_COLUMNS` order (true poses)."""
    outcome: str
    """``captured``, ``reached`` or ``timeout``."""
    payoff: float
    """Invader-territory-centre distance at the end [units] (paper eq. 1)."""
    steps: int
    """Control steps played [-]."""
    dt: float
    """Control period [s]."""

    @property
    def duration_s(self) -> float:
        """Game time [s]."""
        return self.steps * self.dt

    @property
    def times(self) -> np.ndarray:
        """Time of each trajectory row [s]."""
        return np.arange(self.steps + 1) * self.dt

    def summary(self) -> dict[str, float | int | str]:
        """The headline numbers as a JSON-ready dict."""
        return {
            "payoff": float(self.payoff),
            "outcome": self.outcome,
            "steps": int(self.steps),
            "duration_s": float(self.duration_s),
        }

    def to_csv(self, path: str) -> None:
        """Write the trajectory as CSV (``step, t_s`` then the trajectory columns), atomically."""
        buf = io.StringIO()
        table = np.column_stack([np.arange(self.steps + 1), self.times, self.trajectory])
        np.savetxt(
            buf,
            table,
            delimiter=",",
            header=",".join(("step", "t_s", *TRAJECTORY_COLUMNS)),
            comments="",
            fmt=["%d", "%.2f"] + ["%.17g"] * len(TRAJECTORY_COLUMNS),
        )
        atomic.write_text(path, buf.getvalue())

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, GameRecord):
            return NotImplemented
        return (
            self.outcome == other.outcome
            and self.payoff == other.payoff
            and self.steps == other.steps
            and self.dt == other.dt
            and np.array_equal(self.trajectory, other.trajectory, equal_nan=True)
        )

    __hash__ = None  # type: ignore[assignment]


def record_from_buffer(
    buffer: np.ndarray, outcome_code: int, steps: int, payoff: float, dt: float
) -> GameRecord:
    """Build a record from a compiled loop's trajectory buffer (first ``steps + 1`` rows)."""
    return GameRecord(
        trajectory=buffer[: steps + 1].copy(),
        outcome=OUTCOME_NAMES[outcome_code],
        payoff=float(payoff),
        steps=int(steps),
        dt=dt,
    )
