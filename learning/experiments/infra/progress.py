"""Where a long command is: one line per stage, its share of the whole and the time left.

A command of several stages (``territory reproduce``) declares them with their expected
shares of its wall time (measured on a whole run); :class:`Stages` then shows, on a terminal,
one tqdm line per stage: the stage, its share, how far it is, and an estimate of the time the
whole command has left (elapsed time scaled by the share done). Off a terminal it is silent:
logs and pipes get the command's own lines only.
"""

from __future__ import annotations

import sys
import time
from collections.abc import Mapping
from typing import IO, Any


def _clock(seconds: float) -> str:
    seconds = max(0, round(seconds))
    minutes, s = divmod(seconds, 60)
    return f"{minutes} min {s:02d} s" if minutes else f"{s} s"


class Stages:
    """Progress over named stages, each with its expected share of the whole [-].

    ``shares`` maps each stage's name to its expected share (any positive weights; they are
    normalised). :meth:`start` opens a stage's line, :meth:`advance` moves it (the fraction of
    the stage done, 0 to 1), :meth:`finish` closes it. ``stream`` defaults to stderr and the
    lines show only when it is a terminal (``enabled`` overrides).
    """

    def __init__(
        self,
        shares: Mapping[str, float],
        stream: IO[str] | None = None,
        enabled: bool | None = None,
    ) -> None:
        if not shares or any(v <= 0 for v in shares.values()):
            raise ValueError("shares: one positive share per stage is needed")
        total = float(sum(shares.values()))
        self._shares = {name: v / total for name, v in shares.items()}
        self._names = list(shares)
        self._stream = stream if stream is not None else sys.stderr
        self._enabled = self._stream.isatty() if enabled is None else enabled
        self._done = 0.0  # the shares of the finished stages
        self._stage: str | None = None
        self._fraction = 0.0
        self._bar: Any = None
        self._started = time.perf_counter()

    @property
    def done(self) -> float:
        """The share of the whole done [-]: finished stages, and the running one's part."""
        running = self._shares[self._stage] * self._fraction if self._stage else 0.0
        return min(1.0, self._done + running)

    def left(self) -> float | None:
        """Estimated seconds left [s] (elapsed time scaled by the share done), or None."""
        done = self.done
        if done <= 0.0:
            return None
        return (time.perf_counter() - self._started) * (1.0 - done) / done

    def start(self, name: str) -> None:
        """Open stage ``name``'s line (a stage still open is finished first)."""
        if name not in self._shares:
            raise ValueError(f"stage: one of {', '.join(self._names)}, got {name!r}")
        if self._stage is not None:
            self.finish()
        self._stage, self._fraction = name, 0.0
        if self._enabled:
            from tqdm import tqdm

            tqdm.monitor_interval = 0  # no monitor thread: workers may be forked
            k = self._names.index(name) + 1
            share = 100.0 * self._shares[name]
            self._bar = tqdm(
                total=1000,
                desc=f"[{k}/{len(self._names)}] {name} ({share:.0f} % of the whole)",
                bar_format="{desc}: {percentage:3.0f}% |{bar:16}| {elapsed}{postfix}",
                file=self._stream,
                leave=True,
            )
            self._show()

    def advance(self, fraction: float) -> None:
        """The running stage is ``fraction`` (0 to 1) done."""
        if self._stage is None:
            return
        self._fraction = min(1.0, max(self._fraction, fraction))
        self._show()

    def advance_by(self, done: int, total: int) -> None:
        """The running stage has ``done`` of its ``total`` units done (a progress callback)."""
        self.advance(done / total if total else 1.0)

    def finish(self) -> None:
        """Close the running stage's line."""
        if self._stage is None:
            return
        self._fraction = 1.0
        self._show()
        self._done = min(1.0, self._done + self._shares[self._stage])
        self._stage = None
        if self._bar is not None:
            self._bar.close()
            self._bar = None

    def _show(self) -> None:
        if self._bar is None:
            return
        self._bar.update(round(1000 * self._fraction) - self._bar.n)
        left = self.left()
        whole = f"whole {100.0 * self.done:.0f} %"
        self._bar.set_postfix_str(
            whole if left is None else f"{whole}, about {_clock(left)} left", refresh=True
        )

    def write(self, text: str) -> None:
        """Print ``text`` as a line of its own above the open stage's line (on ``stream``)."""
        if self._bar is not None:
            self._bar.write(text, file=self._stream)
        else:
            print(text, file=self._stream, flush=True)

    def __enter__(self) -> Stages:
        return self

    def __exit__(self, *exc: object) -> None:
        self.finish()
