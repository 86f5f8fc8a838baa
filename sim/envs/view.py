"""What the environments' ``render()`` shows: a top-down image or a live window.

:class:`sim.physics.view.TopDownView` draws the arena from above with PyBullet's software renderer
(TinyRenderer, DIRECT mode: no display needed), the same scene as ``territory play --record``:
grey floor and walls, the green territory, any wet patches, the red invader and the blue
guard, posed from the true state. A frame is a ``(size, size, 3)`` uint8 RGB array, row 0 at
the top (north, ``y = arena``), column 0 on the left (``x = 0``).

:class:`PlotWindow` is the kinematic backend's ``human`` mode, a matplotlib window with both
paths. The physics backend's ``human`` mode is PyBullet's own GUI. Both need a display;
:func:`require_display` checks for one first, because PyBullet's GUI ends the whole process
when it cannot open a window.
"""

from __future__ import annotations

import math
import os
import sys

from sim.core.config import GameConfig
from sim.core.policies import GameState

FRAME_INTERVAL = 1.0 / 30.0
"""Game time between two redraws of a :class:`PlotWindow` [s] (about 30 frames per second)."""
_NON_INTERACTIVE = {"agg", "cairo", "pdf", "pgf", "ps", "svg", "template"}


class DisplayError(RuntimeError):
    """``render_mode="human"`` was asked for where no window can be opened."""


def has_display() -> bool:
    """A window can be opened here: the one display check of the project.

    On Linux a window needs an X11 or Wayland display (``DISPLAY`` or ``WAYLAND_DISPLAY``);
    elsewhere the desktop is assumed.
    """
    return not sys.platform.startswith("linux") or bool(
        os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")
    )


def headless_message(what: str) -> str:
    """The one line that says ``render_mode="human"`` cannot open ``what`` here."""
    return (
        f'render_mode="human" needs a display for {what}, and none was found '
        '(DISPLAY and WAYLAND_DISPLAY are unset). Use render_mode="rgb_array" for '
        "headless top-down images."
    )


def require_display(what: str) -> None:
    """Raise :class:`DisplayError` unless a display is available for ``what``."""
    if not has_display():
        raise DisplayError(headless_message(what))


class PlotWindow:
    """A live matplotlib window of the game: arena, territory, both paths and positions.

    Redraws at most every :data:`FRAME_INTERVAL` of game time and pauses that long, so a game
    plays at about real speed.
    """

    def __init__(self, config: GameConfig) -> None:
        require_display("a matplotlib window")
        import matplotlib.pyplot as plt

        backend = plt.get_backend().lower()
        if backend in _NON_INTERACTIVE or backend.startswith("module://matplotlib_inline"):
            raise DisplayError(
                f'render_mode="human" needs an interactive matplotlib backend, got {backend!r} '
                '(set MPLBACKEND, e.g. to "TkAgg"), or use render_mode="rgb_array"'
            )
        from sim.plotting import GUARD_COLOUR, INVADER_COLOUR, draw_arena

        self._plt = plt
        self._fig, ax = plt.subplots(figsize=(6, 6))
        draw_arena(ax, config)
        self._paths = {}
        for name, colour in (("invader", INVADER_COLOUR), ("guard", GUARD_COLOUR)):
            (line,) = ax.plot([], [], color=colour, lw=1.5, label=name)
            (dot,) = ax.plot([], [], "o", color=colour, ms=8)
            self._paths[name] = (line, dot, [], [])
        ax.legend(loc="upper right")
        self._title = ax.set_title("")
        self._last = -math.inf
        plt.show(block=False)

    def show(self, truth: GameState, time_s: float) -> None:
        """Add the true poses at game time ``time_s`` [s]; redraw if a frame is due."""
        if time_s == 0.0:  # a new game: clear the paths
            for _, _, xs, ys in self._paths.values():
                xs.clear()
                ys.clear()
            self._last = -math.inf
        for name, pose in (("invader", truth.invader), ("guard", truth.guard)):
            line, dot, xs, ys = self._paths[name]
            xs.append(pose.x)
            ys.append(pose.y)
        if time_s - self._last < FRAME_INTERVAL:
            return
        self._last = time_s
        for line, dot, xs, ys in self._paths.values():
            line.set_data(xs, ys)
            dot.set_data(xs[-1:], ys[-1:])
        self._title.set_text(f"t = {time_s:5.1f} s")
        self._plt.pause(FRAME_INTERVAL)

    def close(self) -> None:
        """Close the window."""
        self._plt.close(self._fig)
