"""Trajectory figures in the style of the paper's Figs. 3, 8, 9 (matplotlib, headless).

Figures are built with the object-oriented API on an Agg canvas: no pyplot state, no display
needed, safe from worker threads.
"""

from __future__ import annotations

import math
import os
import textwrap
from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np
from matplotlib.axes import Axes
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.patches import Circle, Rectangle
from matplotlib.transforms import offset_copy

from sim.core.config import GameConfig
from sim.core.record import GameRecord
from sim.util import atomic

if TYPE_CHECKING:
    from sim.team.game import TeamRecord

INVADER_COLOUR = "tab:red"
GUARD_COLOUR = "tab:blue"


LEGEND_DROP = 0.5
"""How far below the axes' bottom edge a legend placed under them starts [in]: below the tick
labels and the x label at their default sizes."""


def new_figure(width: float = 6.0, height: float = 6.0, constrained: bool = True) -> Figure:
    """A figure of ``width`` x ``height`` [in] on a headless Agg canvas.

    ``constrained``: the constrained layout moves and shrinks the axes so that every title,
    axis label, tick label and legend (also one placed outside the axes) lies inside the frame
    and no two panels overlap; the price is a layout pass over every artist when the figure is
    drawn (0.1-0.15 s for an arena figure, as long as the rest of its drawing). A figure of
    one panel needs none of that: without it, :func:`save_figure` crops the image to what is
    drawn instead, so nothing is cut off either (the image is then a little smaller).
    """
    fig = Figure(figsize=(width, height), layout="constrained" if constrained else None)
    FigureCanvasAgg(fig)
    return fig


def save_figure(fig: Figure, path: str | os.PathLike[str], dpi: int = 120) -> None:
    """Save ``fig`` as PNG atomically, at ``dpi`` pixels per inch.

    A figure without a layout engine (``new_figure(constrained=False)``) is cropped to its
    drawn content plus a margin of 0.1 in.
    """
    crop = {"bbox_inches": "tight", "pad_inches": 0.1} if fig.get_layout_engine() is None else {}
    with atomic.atomic_path(path, suffix=".png") as tmp:
        fig.savefig(tmp, dpi=dpi, format="png", **crop)


def payoff_limit(config: GameConfig | None = None) -> float:
    """The largest payoff a game can end on [units]: the territory's farthest arena corner.

    A payoff is the invader's final distance to the territory's centre, so it lies in
    ``[0, payoff_limit]``; bands on a payoff axis are clipped to that range.
    """
    c = config or GameConfig()
    return max(
        math.hypot(x - c.territory_x, y - c.territory_y)
        for x in (0.0, c.arena)
        for y in (0.0, c.arena)
    )


def wrap_title(ax: Axes, text: str, fontsize: float) -> str:
    """``text`` broken into lines that fit the width of ``ax``'s column [characters].

    The width is estimated from the figure's width over the grid's columns and an average
    glyph of 0.55 em, so a long title wraps instead of running off the right edge.
    """
    spec = ax.get_subplotspec()
    columns = spec.get_gridspec().ncols if spec is not None else 1
    width_in = 0.85 * ax.get_figure().get_figwidth() / columns
    chars = max(20, int(width_in * 72 / (0.55 * fontsize)))
    out = []
    for line in text.split("\n"):
        # Break after "; " where possible, never inside "a +- b" (a no-break space holds it).
        pieces = line.replace(" +- ", "\u00a0+-\u00a0").split("; ")
        current = ""
        for piece in pieces:
            joined = f"{current}; {piece}" if current else piece
            if len(joined) <= chars or not current:
                current = joined
            else:
                out += textwrap.wrap(current + ";", width=chars, break_on_hyphens=False)
                current = piece
        out += textwrap.wrap(current, width=chars, break_on_hyphens=False) or [""]
    return "\n".join(out).replace("\u00a0", " ")


def place_legend(ax: Axes, fontsize: float = 8, ncol: int | None = None) -> None:
    """The legend of ``ax`` under its x label, off the data; nothing when nothing is labelled.

    ``ncol`` columns (default: 2 from four entries up, else 1); fontsize in points.
    """
    handles, labels = ax.get_legend_handles_labels()
    if not handles:
        return
    fig = ax.get_figure()
    below = offset_copy(ax.transAxes, fig=fig, y=-LEGEND_DROP, units="inches")
    ax.legend(
        handles,
        labels,
        loc="upper center",
        bbox_to_anchor=(0.5, 0.0),
        bbox_transform=below,
        ncol=ncol or (2 if len(handles) >= 4 else 1),
        fontsize=fontsize,
        frameon=False,
    )


def finish_axes(
    ax: Axes,
    xlabel: str,
    ylabel: str,
    title: str,
    *,
    fontsize: float = 10,
    legend_size: float = 7,
    rim: bool = False,
) -> None:
    """Labels, the title (wrapped to fit), a light grid and the legend under the axes.

    ``rim`` draws payoff 2, the territory's rim; ``fontsize`` (title) and ``legend_size`` in
    points.
    """
    if rim:
        ax.axhline(2.0, color="tab:green", ls=":", lw=1.0)
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.set_title(wrap_title(ax, title, fontsize), fontsize=fontsize)
    ax.grid(True, alpha=0.3)
    place_legend(ax, legend_size)


def draw_arena(ax: Axes, config: GameConfig) -> None:
    """Arena square and territory circle, in units."""
    ax.add_patch(Rectangle((0, 0), config.arena, config.arena, fill=False, lw=1.5, color="k"))
    ax.add_patch(
        Circle(
            (config.territory_x, config.territory_y),
            config.territory_radius,
            color="tab:green",
            alpha=0.35,
            label="territory",
        )
    )
    margin = 0.03 * config.arena
    ax.set_xlim(-margin, config.arena + margin)
    ax.set_ylim(-margin, config.arena + margin)
    ax.set_aspect("equal")
    ax.set_xlabel("x [units]")
    ax.set_ylabel("y [units]")
    ax.grid(True, alpha=0.3)


def draw_game(
    ax: Axes,
    record: GameRecord,
    config: GameConfig,
    alpha: float = 1.0,
    label: bool = True,
) -> None:
    """Both paths, start (o) and end (x) markers, and the capture circle round the guard."""
    traj = record.trajectory
    for col, colour, name in ((0, INVADER_COLOUR, "invader"), (3, GUARD_COLOUR, "guard")):
        xs, ys = traj[:, col], traj[:, col + 1]
        ax.plot(xs, ys, color=colour, lw=1.6, alpha=alpha, label=name if label else None)
        ax.plot(xs[0], ys[0], "o", color=colour, ms=7, alpha=alpha)
        ax.plot(xs[-1], ys[-1], "x", color=colour, ms=9, mew=2, alpha=alpha)
    ax.add_patch(
        Circle(
            (traj[-1, 3], traj[-1, 4]),
            config.capture_distance,
            fill=False,
            ls="--",
            color=GUARD_COLOUR,
            alpha=0.7 * alpha,
            label="capture distance" if label else None,
        )
    )


def arena_figure(config: GameConfig) -> tuple[Figure, Axes]:
    """A new square figure with the arena and the territory drawn (one panel: cropped)."""
    fig = new_figure(constrained=False)
    ax = fig.add_subplot()
    draw_arena(ax, config)
    return fig, ax


def plot_game(
    record: GameRecord,
    config: GameConfig,
    path: str | os.PathLike[str],
    title: str = "",
) -> None:
    """Write one game's trajectories as a PNG (paper Fig. 3/8 style)."""
    fig, ax = arena_figure(config)
    draw_game(ax, record, config)
    subtitle = f"{record.outcome}, payoff {record.payoff:.3f}, {record.duration_s:.2f} s"
    ax.set_title(wrap_title(ax, f"{title}\n{subtitle}" if title else subtitle, 12), fontsize=12)
    place_legend(ax, 8, ncol=4)
    save_figure(fig, path)


def plot_games(
    records: Sequence[GameRecord],
    config: GameConfig,
    path: str | os.PathLike[str],
    title: str = "",
) -> None:
    """Overlay several games (paper Fig. 16/17 style): one figure, faint repeated paths."""
    fig, ax = arena_figure(config)
    alpha = float(np.clip(2.0 / max(len(records), 1), 0.25, 1.0))
    for k, rec in enumerate(records):
        draw_game(ax, rec, config, alpha=alpha, label=k == 0)
    payoffs = np.array([r.payoff for r in records])
    text = f"{title}\n{len(records)} games, payoff {payoffs.mean():.3f} +- {payoffs.std():.3f}"
    ax.set_title(wrap_title(ax, text, 12), fontsize=12)
    place_legend(ax, 8, ncol=4)
    save_figure(fig, path)


def plot_team_game(
    record: TeamRecord,
    config: GameConfig,
    path: str | os.PathLike[str],
    title: str = "",
) -> None:
    """Write a team game's paths as a PNG: every player, one colour per team.

    Invaders in :data:`INVADER_COLOUR`, guards in :data:`GUARD_COLOUR`, each path labelled
    ``I_k`` / ``G_k`` at its start (o); an end (x), the capture circles round the guards' final
    positions. ``record`` is a :class:`sim.team.game.TeamRecord` with its trajectory.
    """
    if record.trajectory is None:
        raise ValueError("plot_team_game: the game was played without a trajectory")
    traj = record.trajectory
    n, m = record.n_invaders, record.n_guards
    fig, ax = arena_figure(config)
    for role, count, first, colour in (("I", n, 0, INVADER_COLOUR), ("G", m, n, GUARD_COLOUR)):
        for k in range(count):
            col = 3 * (first + k)
            xs, ys = traj[:, col], traj[:, col + 1]
            name = ("invaders" if role == "I" else "guards") if k == 0 else None
            ax.plot(xs, ys, color=colour, lw=1.4, label=name)
            ax.plot(xs[0], ys[0], "o", color=colour, ms=6)
            ax.plot(xs[-1], ys[-1], "x", color=colour, ms=8, mew=2)
            ax.annotate(
                f"{role}{k}",
                (xs[0], ys[0]),
                textcoords="offset points",
                xytext=(4, 4),
                fontsize=8,
                color=colour,
            )
            if role == "G":
                ax.add_patch(
                    Circle(
                        (xs[-1], ys[-1]),
                        config.capture_distance,
                        fill=False,
                        ls="--",
                        color=GUARD_COLOUR,
                        alpha=0.6,
                        label="capture distance" if k == 0 else None,
                    )
                )
    subtitle = (
        f"team payoff {record.team_payoff:.3f}, {record.reached} / {n} reached, "
        f"{record.duration_s:.2f} s"
    )
    ax.set_title(f"{title}\n{subtitle}" if title else subtitle)
    ax.legend(loc="upper right", fontsize=8)
    save_figure(fig, path)
